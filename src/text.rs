//! Text read from files. Files as editors save them: the UTF-8 byte-order mark (U+FEFF, the bytes
//! EF BB BF) that some write first (a spreadsheet's "CSV UTF-8", Windows Notepad) is no part of
//! the text, and what reads a file by hand takes it off here (the `csv` crate's reader skips it
//! by itself). And the one check that a list read from a file names nothing twice: parameters of
//! a fit file, columns and conditions of a table, the conditions of a comparison's side, fields
//! of a message.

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

/// The first item equal to one before it, with its index: `None` when every item is distinct.
pub fn first_repeat<T: PartialEq>(items: &[T]) -> Option<(usize, &T)> {
    items
        .iter()
        .enumerate()
        .find(|(i, item)| items[..*i].contains(item))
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

    #[test]
    fn the_second_of_two_equal_items_is_named() {
        assert_eq!(first_repeat(&["a", "b", "c"]), None);
        assert_eq!(first_repeat(&["a", "b", "a", "b"]), Some((2, &"a")));
        assert_eq!(first_repeat::<u8>(&[]), None);
    }
}
