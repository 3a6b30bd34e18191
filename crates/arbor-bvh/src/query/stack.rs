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
    #[should_panic]
    fn a_push_beyond_the_capacity_panics() {
        let mut s: Stack<u32, 2> = Stack::new();
        for i in 0..3 {
            s.push(i);
        }
    }
}
