//! The traversal stack every tree's queries share: a fixed array that is not cleared when
//! made. Clearing it per ray costs more than a shallow query: the binary traversal's zeroed
//! 1 KB stack was 2.7 % of all instructions on suzanne's primary rays, and about 95
//! instructions a ray (a `memset`) on the bunny's, under callgrind.

use std::mem::MaybeUninit;

/// A stack of at most `CAP` entries. A push beyond `CAP` panics (bounds-checked): the trees
/// that use it bound their depth ([`crate::MAX_DEPTH`]).
pub(crate) struct Stack<T: Copy, const CAP: usize> {
    entries: [MaybeUninit<T>; CAP],
    len: usize,
}

impl<T: Copy, const CAP: usize> Stack<T, CAP> {
    #[inline(always)]
    pub fn new() -> Self {
        Self {
            entries: [const { MaybeUninit::uninit() }; CAP],
            len: 0,
        }
    }

    #[inline(always)]
    pub fn push(&mut self, e: T) {
        self.entries[self.len] = MaybeUninit::new(e);
        self.len += 1;
    }

    #[inline(always)]
    pub fn pop(&mut self) -> Option<T> {
        self.len = self.len.checked_sub(1)?;
        // SAFETY: every slot below `len` was written by `push`.
        Some(unsafe { self.entries[self.len].assume_init() })
    }
}

impl<T: Copy, const CAP: usize> Stack<T, CAP> {
    /// Sort the top `k` entries (`k <= len`) so that the one of least `key` is on top and
    /// the greatest deepest (insertion sort: `k` is a node's hit children, at most 8). Entries
    /// of equal keys pop in the order they were pushed.
    #[inline(always)]
    pub fn sort_top_by_descending(&mut self, k: usize, key: impl Fn(&T) -> f32) {
        debug_assert!(k <= self.len);
        let base = self.len - k;
        // SAFETY: the slots `base..len` were written by `push`.
        let top = unsafe {
            &mut *(&mut self.entries[base..self.len] as *mut [MaybeUninit<T>] as *mut [T])
        };
        for i in 1..top.len() {
            let e = top[i];
            let mut j = i;
            while j > 0 && key(&top[j - 1]) <= key(&e) {
                top[j] = top[j - 1];
                j -= 1;
            }
            top[j] = e;
        }
    }
}

impl<T: Copy, const CAP: usize> Default for Stack<T, CAP> {
    #[inline(always)]
    fn default() -> Self {
        Self::new()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pops_what_was_pushed_last_first() {
        let mut s: Stack<(u32, f32), 4> = Stack::new();
        assert_eq!(s.pop(), None);
        for i in 0..4 {
            s.push((i, i as f32));
        }
        for i in (0..4).rev() {
            assert_eq!(s.pop(), Some((i, i as f32)));
        }
        assert_eq!(s.pop(), None);
    }

    #[test]
    fn sorting_the_top_puts_the_least_on_top_and_leaves_the_rest() {
        let mut s: Stack<(u32, f32), 8> = Stack::new();
        for (i, t) in [9.0, 3.0, 1.0, 2.0, 1.0].into_iter().enumerate() {
            s.push((i as u32, t));
        }
        s.sort_top_by_descending(4, |e| e.1);
        let popped: Vec<_> = std::iter::from_fn(|| s.pop()).collect();
        assert_eq!(
            popped,
            vec![(2, 1.0), (4, 1.0), (3, 2.0), (1, 3.0), (0, 9.0)],
            "ascending from the top, equal keys in the order pushed"
        );
    }

    #[test]
    #[should_panic]
    fn a_push_beyond_the_capacity_panics() {
        let mut s: Stack<u32, 2> = Stack::new();
        for i in 0..3 {
            s.push(i);
        }
    }
}
