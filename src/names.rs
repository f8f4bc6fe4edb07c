//! The one check that a list names nothing twice: parameters of a fit file, columns and
//! conditions of a table, the conditions of a comparison's side, fields of a message.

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
    fn the_second_of_two_equal_items_is_named() {
        assert_eq!(first_repeat(&["a", "b", "c"]), None);
        assert_eq!(first_repeat(&["a", "b", "a", "b"]), Some((2, &"a")));
        assert_eq!(first_repeat::<u8>(&[]), None);
    }
}
