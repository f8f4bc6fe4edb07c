//! Text files as editors save them: the UTF-8 byte-order mark (U+FEFF, the bytes EF BB BF) that
//! some write first (a spreadsheet's "CSV UTF-8", Windows Notepad) is no part of the text, and
//! what reads a file by hand takes it off here. The `csv` crate's reader skips it by itself.

/// The byte-order mark as text.
pub const BOM: &str = "\u{feff}";

/// `text` without a leading byte-order mark.
pub fn without_bom(text: &str) -> &str {
    text.strip_prefix(BOM).unwrap_or(text)
}

/// `bytes` without a leading byte-order mark (a file's first bytes, read before they are known
/// to be text).
pub fn without_bom_bytes(bytes: &[u8]) -> &[u8] {
    bytes.strip_prefix(BOM.as_bytes()).unwrap_or(bytes)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_a_leading_mark_is_taken_off() {
        assert_eq!(without_bom("\u{feff}condition,x"), "condition,x");
        assert_eq!(without_bom("a\u{feff}"), "a\u{feff}");
        assert_eq!(without_bom(""), "");
        assert_eq!(without_bom_bytes(b"\xEF\xBB\xBFPAR1"), b"PAR1");
        assert_eq!(without_bom_bytes(b"\xEF\xBB"), b"\xEF\xBB");
    }
}
