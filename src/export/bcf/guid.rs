//! GUIDs for BCF parts and checks of IFC GlobalIds.

/// A lowercase UUID (BCF 3.0 wants lowercase) derived from `parts`: the same parts give the same
/// GUID, so exports are reproducible. Version 8 ("custom", RFC 9562): a content hash, not random.
pub(super) fn derive(parts: &[&str]) -> String {
    // Two FNV-1a streams with different offsets give 128 bits; we need identity, not secrecy.
    let mut a: u64 = 0xcbf2_9ce4_8422_2325;
    let mut b: u64 = 0x6c62_272e_07bb_0142;
    for part in parts {
        for byte in part.bytes().chain([0xff]) {
            a = (a ^ u64::from(byte)).wrapping_mul(0x0000_0100_0000_01b3);
            b = (b ^ u64::from(byte))
                .wrapping_mul(0x0000_0100_0000_01b3)
                .rotate_left(5);
        }
    }
    let mut bytes = [0u8; 16];
    bytes[..8].copy_from_slice(&a.to_be_bytes());
    bytes[8..].copy_from_slice(&b.to_be_bytes());
    bytes[6] = (bytes[6] & 0x0f) | 0x80; // version 8
    bytes[8] = (bytes[8] & 0x3f) | 0x80; // RFC 4122 variant
    let hex: String = bytes.iter().map(|b| format!("{b:02x}")).collect();
    format!(
        "{}-{}-{}-{}-{}",
        &hex[..8],
        &hex[8..12],
        &hex[12..16],
        &hex[16..20],
        &hex[20..]
    )
}

/// Whether `text` has the form of a compressed IFC GlobalId: 22 characters of `0-9A-Za-z_$`,
/// the first one `0`–`3` (the 128-bit value's top two bits).
pub(super) fn is_ifc_global_id(text: &str) -> bool {
    text.len() == 22
        && text
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || b == b'_' || b == b'$')
        && matches!(text.as_bytes()[0], b'0'..=b'3')
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn derived_guids_are_stable_distinct_and_well_formed() {
        let a = derive(&["topic", "1"]);
        assert_eq!(a, derive(&["topic", "1"]));
        assert_ne!(a, derive(&["topic", "2"]));
        // Part boundaries matter: ("ab", "c") is not ("a", "bc").
        assert_ne!(derive(&["ab", "c"]), derive(&["a", "bc"]));
        let shape: Vec<usize> = a.split('-').map(str::len).collect();
        assert_eq!(shape, [8, 4, 4, 4, 12]);
        assert!(
            a.chars()
                .all(|c| c == '-' || c.is_ascii_digit() || ('a'..='f').contains(&c))
        );
        assert_eq!(&a[14..15], "8");
    }

    #[test]
    fn recognises_ifc_global_ids() {
        assert!(is_ifc_global_id("2O2Fr$t4X7Zf8NOew3FLOH"));
        assert!(!is_ifc_global_id("2O2Fr$t4X7Zf8NOew3FLO")); // 21 characters
        assert!(!is_ifc_global_id("4O2Fr$t4X7Zf8NOew3FLOH")); // top bits out of range
        assert!(!is_ifc_global_id("2O2Fr$t4X7Zf8NOew3FL-H"));
    }
}
