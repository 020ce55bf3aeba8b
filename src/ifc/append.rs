//! Appending entities to an existing STEP file without touching a byte of it.
//!
//! [`append_entities`] finds the end of the DATA section (its `ENDSEC;`, outside strings and
//! comments) and inserts new entity lines just before it. Every original byte is kept, in order:
//! the output is the input with one contiguous insertion. The header is not changed.

/// Why entities could not be appended.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum AppendError {
    /// The file has no `DATA;` section closed by `ENDSEC;`.
    #[error("no DATA section closed by ENDSEC; was found (line {line}): {reason}")]
    NoDataSection {
        /// The line where the scan stopped.
        line: usize,
        /// What was missing.
        reason: &'static str,
    },
}

/// Returns `original` with `entity_lines` (each ending in `\n`) inserted before the last DATA
/// section's `ENDSEC;`. Line endings follow the original: CRLF files get CRLF lines.
///
/// # Errors
/// [`AppendError::NoDataSection`] when the DATA section or its end cannot be found (a truncated
/// file, an unterminated string or comment).
pub fn append_entities(original: &[u8], entity_lines: &str) -> Result<Vec<u8>, AppendError> {
    let end = data_section_end(original)?;
    // Insert at the start of the ENDSEC line so the new entities sit on their own lines.
    let line_start = original[..end]
        .iter()
        .rposition(|&b| b == b'\n')
        .map_or(0, |i| i + 1);
    let only_blanks_before = original[line_start..end]
        .iter()
        .all(|b| b.is_ascii_whitespace());
    let at = if only_blanks_before { line_start } else { end };
    let crlf = original.windows(2).any(|w| w == b"\r\n");
    let newline: &[u8] = if crlf { b"\r\n" } else { b"\n" };

    let mut out = Vec::with_capacity(original.len() + entity_lines.len() + 64);
    out.extend_from_slice(&original[..at]);
    if !only_blanks_before {
        out.extend_from_slice(newline);
    }
    for line in entity_lines.lines() {
        out.extend_from_slice(line.as_bytes());
        out.extend_from_slice(newline);
    }
    out.extend_from_slice(&original[at..]);
    Ok(out)
}

/// Byte offset of the `ENDSEC;` that closes the last DATA section.
fn data_section_end(bytes: &[u8]) -> Result<usize, AppendError> {
    let mut i = 0;
    let mut line = 1;
    let mut in_data = false;
    let mut last_end = None;
    let mut statement_start = true;
    while i < bytes.len() {
        match bytes[i] {
            b'\n' => line += 1,
            b'\'' => {
                // A string: '' is an escaped quote; the string ends at a lone quote.
                i += 1;
                loop {
                    match bytes.get(i) {
                        None => return Err(no_data(line, "a string is not terminated")),
                        Some(b'\'') if bytes.get(i + 1) == Some(&b'\'') => i += 2,
                        Some(b'\'') => break,
                        Some(b'\n') => {
                            line += 1;
                            i += 1;
                        }
                        Some(_) => i += 1,
                    }
                }
            }
            b'/' if bytes.get(i + 1) == Some(&b'*') => {
                i += 2;
                loop {
                    match bytes.get(i) {
                        None => return Err(no_data(line, "a comment is not terminated")),
                        Some(b'*') if bytes.get(i + 1) == Some(&b'/') => {
                            i += 1;
                            break;
                        }
                        Some(b'\n') => {
                            line += 1;
                            i += 1;
                        }
                        Some(_) => i += 1,
                    }
                }
            }
            b';' => statement_start = true,
            b if statement_start && !b.is_ascii_whitespace() => {
                statement_start = false;
                let rest = &bytes[i..];
                if keyword_at(rest, b"DATA") {
                    in_data = true;
                } else if keyword_at(rest, b"ENDSEC") && in_data {
                    in_data = false;
                    last_end = Some(i);
                }
            }
            _ => {}
        }
        i += 1;
    }
    match (last_end, in_data) {
        (_, true) => Err(no_data(line, "the DATA section has no ENDSEC;")),
        (Some(end), false) => Ok(end),
        (None, false) => Err(no_data(line, "the file has no DATA; section")),
    }
}

/// Whether `rest` starts with `keyword` followed by optional blanks and `;` or `(` (DATA may carry
/// parameters in ISO 10303-21 edition 3).
fn keyword_at(rest: &[u8], keyword: &[u8]) -> bool {
    rest.len() > keyword.len()
        && rest[..keyword.len()].eq_ignore_ascii_case(keyword)
        && rest[keyword.len()..]
            .iter()
            .find(|b| !b.is_ascii_whitespace())
            .is_some_and(|&b| b == b';' || b == b'(')
}

fn no_data(line: usize, reason: &'static str) -> AppendError {
    AppendError::NoDataSection { line, reason }
}

#[cfg(test)]
mod tests {
    use super::*;

    const FILE: &str = "ISO-10303-21;\nHEADER;\nFILE_DESCRIPTION(('ENDSEC; in a string'),'2;1');\nENDSEC;\n\
        DATA;\n#1=IFCPROJECT('0YvctVUKr0kugbFTf53O9L',$,'It''s ENDSEC;',$,$,$,$,$,$);\n/* ENDSEC; */\nENDSEC;\nEND-ISO-10303-21;\n";

    #[test]
    fn inserts_before_the_data_sections_endsec_and_keeps_every_original_byte() {
        let out = append_entities(FILE.as_bytes(), "#2=IFCWALL();\n#3=IFCSLAB();\n").unwrap();
        let text = String::from_utf8(out).unwrap();
        let expected = FILE.replace(
            "*/\nENDSEC;\nEND",
            "*/\n#2=IFCWALL();\n#3=IFCSLAB();\nENDSEC;\nEND",
        );
        assert_eq!(text, expected);
    }

    #[test]
    fn keeps_crlf_line_endings() {
        let crlf = FILE.replace('\n', "\r\n");
        let out = append_entities(crlf.as_bytes(), "#2=IFCWALL();\n").unwrap();
        let text = String::from_utf8(out).unwrap();
        assert!(
            text.contains("*/\r\n#2=IFCWALL();\r\nENDSEC;\r\nEND-ISO"),
            "{text:?}"
        );
        assert_eq!(text.replace("#2=IFCWALL();\r\n", ""), crlf);
    }

    #[test]
    fn endsec_on_the_same_line_as_the_last_entity_gets_a_line_break() {
        let file = "ISO-10303-21;HEADER;ENDSEC;DATA;#1=IFCPROJECT();ENDSEC;END-ISO-10303-21;";
        let out =
            String::from_utf8(append_entities(file.as_bytes(), "#2=X();\n").unwrap()).unwrap();
        assert_eq!(
            out,
            "ISO-10303-21;HEADER;ENDSEC;DATA;#1=IFCPROJECT();\n#2=X();\nENDSEC;END-ISO-10303-21;"
        );
    }

    #[test]
    fn truncated_files_are_refused_with_the_line() {
        let truncated = &FILE[..FILE.find("/* ENDSEC").unwrap()];
        let err = append_entities(truncated.as_bytes(), "#2=X();\n").unwrap_err();
        assert_eq!(
            err,
            AppendError::NoDataSection {
                line: 7,
                reason: "the DATA section has no ENDSEC;"
            }
        );
        let open_string = "ISO-10303-21;HEADER;ENDSEC;DATA;#1=IFCPROJECT('abc);\nENDSEC;";
        assert!(
            append_entities(open_string.as_bytes(), "")
                .unwrap_err()
                .to_string()
                .contains("string")
        );
        assert!(
            append_entities(b"", "")
                .unwrap_err()
                .to_string()
                .contains("no DATA")
        );
    }
}
