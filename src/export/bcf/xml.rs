//! A minimal, correct XML writer: escaping, indentation, balanced tags.
//!
//! BCF parts are small, so building them as strings is simpler than a streaming library and lets
//! the tests compare text directly.

/// Builds one XML document. Tags are closed in the reverse order they were opened.
pub(crate) struct Xml {
    out: String,
    open: Vec<&'static str>,
}

impl Xml {
    /// Starts a document with the UTF-8 declaration.
    pub(crate) fn new() -> Xml {
        Xml {
            out: String::from("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"),
            open: Vec::new(),
        }
    }

    /// Opens `<tag attr="value" …>`; attributes whose value is `None` are left out.
    pub(crate) fn open(&mut self, tag: &'static str, attrs: &[(&str, Option<&str>)]) -> &mut Xml {
        self.start_tag(tag, attrs);
        self.out.push_str(">\n");
        self.open.push(tag);
        self
    }

    /// Closes the most recently opened tag.
    pub(crate) fn close(&mut self) -> &mut Xml {
        // Only our own builders call this, always paired with `open`.
        let tag = self.open.pop().expect("close() without a matching open()");
        self.indent();
        self.out.push_str("</");
        self.out.push_str(tag);
        self.out.push_str(">\n");
        self
    }

    /// Writes `<tag>text</tag>`.
    pub(crate) fn leaf(&mut self, tag: &'static str, text: &str) -> &mut Xml {
        self.start_tag(tag, &[]);
        self.out.push('>');
        push_escaped(&mut self.out, text, false);
        self.out.push_str("</");
        self.out.push_str(tag);
        self.out.push_str(">\n");
        self
    }

    /// Writes `<tag>number</tag>` for a finite double, in the shortest form that round-trips.
    pub(crate) fn number(&mut self, tag: &'static str, value: f64) -> &mut Xml {
        self.leaf(tag, &format_double(value))
    }

    /// Writes `<tag attr="value" … />`.
    pub(crate) fn empty(&mut self, tag: &'static str, attrs: &[(&str, Option<&str>)]) -> &mut Xml {
        self.start_tag(tag, attrs);
        self.out.push_str("/>\n");
        self
    }

    /// Returns the finished document.
    pub(crate) fn finish(self) -> String {
        debug_assert!(self.open.is_empty(), "unclosed tags: {:?}", self.open);
        self.out
    }

    fn start_tag(&mut self, tag: &str, attrs: &[(&str, Option<&str>)]) {
        self.indent();
        self.out.push('<');
        self.out.push_str(tag);
        for (name, value) in attrs {
            if let Some(value) = value {
                self.out.push(' ');
                self.out.push_str(name);
                self.out.push_str("=\"");
                push_escaped(&mut self.out, value, true);
                self.out.push('"');
            }
        }
    }

    fn indent(&mut self) {
        for _ in 0..self.open.len() {
            self.out.push_str("  ");
        }
    }
}

/// Appends `text` escaped for XML 1.0 character data (or an attribute value when `attr`).
///
/// Characters XML 1.0 cannot carry at all (most C0 controls, lone surrogates cannot occur in a
/// Rust `str`, U+FFFE/U+FFFF) are replaced with U+FFFD so the document stays well-formed.
fn push_escaped(out: &mut String, text: &str, attr: bool) {
    for c in text.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' if attr => out.push_str("&quot;"),
            '\'' if attr => out.push_str("&apos;"),
            // Attribute values are normalised by parsers: keep line breaks and tabs as references.
            '\n' if attr => out.push_str("&#10;"),
            '\r' => out.push_str("&#13;"),
            '\t' if attr => out.push_str("&#9;"),
            '\t' | '\n' => out.push(c),
            c if (c as u32) < 0x20 || c == '\u{FFFE}' || c == '\u{FFFF}' => out.push('\u{FFFD}'),
            c => out.push(c),
        }
    }
}

/// Formats a double as xs:double: finite values only (callers guarantee it), never `-0`.
fn format_double(value: f64) -> String {
    let value = if value == 0.0 { 0.0 } else { value };
    let text = format!("{value}");
    if text.contains(['.', 'e', 'E']) {
        text
    } else {
        format!("{text}.0")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn escapes_markup_quotes_and_controls() {
        let mut xml = Xml::new();
        xml.open("A", &[("Name", Some("a\"b'<&>\nc")), ("Skipped", None)]);
        xml.leaf("T", "Müller & Söhne <Kran> 🚧 \u{1}");
        xml.close();
        let text = xml.finish();
        assert!(
            text.contains(r#"<A Name="a&quot;b&apos;&lt;&amp;&gt;&#10;c">"#),
            "{text}"
        );
        assert!(
            text.contains("<T>Müller &amp; Söhne &lt;Kran&gt; 🚧 \u{FFFD}</T>"),
            "{text}"
        );
        assert!(!text.contains("Skipped"));
        assert!(text.ends_with("</A>\n"));
    }

    #[test]
    fn doubles_are_plain_xs_double_literals() {
        assert_eq!(format_double(3.0), "3.0");
        assert_eq!(format_double(-0.0), "0.0");
        assert_eq!(format_double(0.25), "0.25");
        assert_eq!(format_double(1e21), "1000000000000000000000.0");
    }
}
