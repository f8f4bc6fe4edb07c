//! Many inputs worked through at once, as every command that reads a batch of files does: in
//! parallel (rayon's threads), the results in the inputs' order whatever order they finish in,
//! one result per input — an input that fails is an error in its place and the others go on, so
//! that one bad file does not stop a campaign.
//!
//! The library draws no progress bar: `progress` is called once as each input is done, and a
//! caller with a terminal ticks its own (the `brakeval` binary passes one that advances its bar).

use rayon::prelude::*;

use crate::error::{Error, Result};

/// Run `each` on every item of `items` in parallel. The results come back in the items' order,
/// one per item, an error in the place of an item that failed; `progress` is called as each item
/// is done.
pub fn map<T, R>(
    items: &[T],
    progress: &(dyn Fn() + Sync),
    each: impl Fn(&T) -> Result<R> + Sync,
) -> Vec<Result<R>>
where
    T: Sync,
    R: Send,
{
    items
        .par_iter()
        .map(|item| {
            let result = each(item);
            progress();
            result
        })
        .collect()
}

/// [`map`] a chunk of `chunk` items at a time: each chunk's results are handed to `done`, in the
/// items' order, before the next chunk is started, so that what is held at once is a chunk's
/// results, not the batch's (a campaign of any size streams to its output). An error from `done`
/// (an output that cannot be written) ends the batch and is returned.
pub fn for_each_chunk<T, R, E>(
    items: &[T],
    chunk: usize,
    progress: &(dyn Fn() + Sync),
    each: impl Fn(&T) -> Result<R> + Sync,
    mut done: impl FnMut(Vec<Result<R>>) -> std::result::Result<(), E>,
) -> std::result::Result<(), E>
where
    T: Sync,
    R: Send,
{
    for items in items.chunks(chunk.max(1)) {
        done(map(items, progress, &each))?;
    }
    Ok(())
}

/// How many inputs a chunk of [`for_each_chunk`] holds: enough to keep every thread busy, few
/// enough that memory is bounded by the inputs in flight and not by the campaign.
pub fn chunk_len() -> usize {
    4 * rayon::current_num_threads().max(1)
}

/// The results of a batch split into what succeeded and what failed, each in the inputs' order.
pub fn split<R>(results: Vec<Result<R>>) -> (Vec<R>, Vec<Error>) {
    let (mut ok, mut failed) = (Vec::new(), Vec::new());
    for result in results {
        match result {
            Ok(r) => ok.push(r),
            Err(e) => failed.push(e),
        }
    }
    (ok, failed)
}

/// A `progress` for a caller that shows none.
pub fn no_progress() {}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::{AtomicUsize, Ordering};

    fn halve(n: &u32) -> Result<u32> {
        if n % 2 == 0 {
            Ok(n / 2)
        } else {
            Err(Error::input(n.to_string(), "odd"))
        }
    }

    #[test]
    fn results_keep_the_inputs_order_and_a_failure_its_place() {
        let items: Vec<u32> = (0..200).collect();
        let ticks = AtomicUsize::new(0);
        let results = map(
            &items,
            &|| {
                ticks.fetch_add(1, Ordering::Relaxed);
            },
            halve,
        );
        assert_eq!(ticks.load(Ordering::Relaxed), items.len());
        for (n, result) in items.iter().zip(&results) {
            match result {
                Ok(half) => assert_eq!(*half * 2, *n),
                Err(e) => assert_eq!(e.subject, n.to_string()),
            }
        }
        let (ok, failed) = split(results);
        assert_eq!(ok, (0..100).collect::<Vec<_>>());
        assert_eq!(failed.len(), 100);
        assert_eq!(failed[0].subject, "1");
    }

    #[test]
    fn chunks_arrive_in_order_and_an_error_of_done_ends_the_batch() {
        let items: Vec<u32> = (0..10).map(|n| 2 * n).collect();
        let mut seen = Vec::new();
        let ended = for_each_chunk(&items, 3, &no_progress, halve, |results| {
            assert!(results.len() <= 3);
            seen.extend(results.into_iter().map(Result::unwrap));
            if seen.len() >= 6 {
                Err("full")
            } else {
                Ok(())
            }
        });
        assert_eq!(ended, Err("full"));
        assert_eq!(
            seen,
            [0, 1, 2, 3, 4, 5],
            "the chunk after the error is not started"
        );
        assert!(chunk_len() >= 4);
    }
}
