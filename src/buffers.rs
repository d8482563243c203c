//! Recycled frame-sized buffers.
//!
//! Every frame needs the same buffers (file bytes, planes, codes, PNG
//! bytes), so the pipeline hands them back here when a frame is done and
//! the next frame takes them again. The allocator then never sees a frame's
//! megabytes freed and asked for again: no page faults on fresh memory and
//! no heap fragmentation that makes peak memory creep with sequence length
//! (docs/bench.md, "Memory and length").

use std::sync::Mutex;

/// A bounded free list of vectors of one kind.
#[derive(Debug)]
pub struct Recycler<T> {
    free: Mutex<Vec<Vec<T>>>,
    keep: usize,
}

impl<T> Recycler<T> {
    /// A free list holding at most `keep` vectors (0: recycles nothing).
    pub fn new(keep: usize) -> Recycler<T> {
        Recycler { free: Mutex::new(Vec::new()), keep }
    }

    /// A returned vector as it was given back, or a fresh empty one.
    fn pop(&self) -> Vec<T> {
        self.free.lock().map(|mut f| f.pop()).unwrap_or(None).unwrap_or_default()
    }

    /// The returned vector that best fits `len` elements: the smallest that
    /// holds them, else the largest (so one pool can serve buffers of several
    /// sizes, as an acuity pyramid's levels, without growing any of them).
    fn pop_fit(&self, len: usize) -> Vec<T> {
        let Ok(mut f) = self.free.lock() else {
            return Vec::new();
        };
        let fits = |v: &Vec<T>| v.capacity() >= len;
        let best = (0..f.len()).min_by_key(|&i| {
            let c = f[i].capacity();
            if fits(&f[i]) {
                (0, c)
            } else {
                (1, usize::MAX - c)
            }
        });
        best.map(|i| f.swap_remove(i)).unwrap_or_default()
    }

    /// An empty vector, with the allocation of a returned one if there is one.
    pub fn take(&self) -> Vec<T> {
        let mut v = self.pop();
        v.clear();
        v
    }

    /// Returns a vector's allocation for reuse (dropped when the list is full).
    pub fn give(&self, v: Vec<T>) {
        if v.capacity() == 0 {
            return;
        }
        if let Ok(mut f) = self.free.lock() {
            if f.len() < self.keep {
                f.push(v);
            }
        }
    }
}

impl<T: Clone> Recycler<T> {
    /// `len` copies of `value`, in the best-fitting recycled allocation.
    pub fn take_filled(&self, len: usize, value: T) -> Vec<T> {
        let mut v = self.pop_fit(len);
        v.clear();
        v.resize(len, value);
        v
    }

    /// `len` elements for a caller that overwrites every one of them: a
    /// recycled vector keeps its old contents (so nothing is written here, a
    /// frame-sized memset saved), a fresh one is filled with `fill`.
    pub fn take_overwritten(&self, len: usize, fill: T) -> Vec<T> {
        let mut v = self.pop_fit(len);
        v.truncate(len);
        v.resize(len, fill);
        v
    }

    /// A copy of `src`, in the best-fitting recycled allocation.
    pub fn take_copy(&self, src: &[T]) -> Vec<T> {
        let mut v = self.pop_fit(src.len());
        v.clear();
        v.extend_from_slice(src);
        v
    }
}

/// Where a stage takes its buffers from: a [`Recycler`], or fresh
/// allocations (a library caller with one frame). The caller that owns the
/// pools (the pipeline) decides; kernels only take and give.
#[derive(Debug)]
pub struct Buffers<'a, T>(Option<&'a Recycler<T>>);

impl<T> Clone for Buffers<'_, T> {
    fn clone(&self) -> Self {
        *self
    }
}

impl<T> Copy for Buffers<'_, T> {}

impl<'a, T> Buffers<'a, T> {
    /// Fresh allocations, nothing given back.
    pub const FRESH: Buffers<'a, T> = Buffers(None);

    /// Buffers from `pool`.
    pub fn from(pool: &'a Recycler<T>) -> Buffers<'a, T> {
        Buffers(Some(pool))
    }

    /// An empty vector ([`Recycler::take`]).
    pub fn take(self) -> Vec<T> {
        self.0.map(Recycler::take).unwrap_or_default()
    }

    /// Gives a vector back ([`Recycler::give`]); dropped without a pool.
    pub fn give(self, v: Vec<T>) {
        if let Some(p) = self.0 {
            p.give(v);
        }
    }
}

impl<T: Clone> Buffers<'_, T> {
    /// `len` copies of `value` ([`Recycler::take_filled`]).
    pub fn take_filled(self, len: usize, value: T) -> Vec<T> {
        match self.0 {
            Some(p) => p.take_filled(len, value),
            None => vec![value; len],
        }
    }

    /// `len` elements the caller overwrites ([`Recycler::take_overwritten`]).
    pub fn take_overwritten(self, len: usize, fill: T) -> Vec<T> {
        match self.0 {
            Some(p) => p.take_overwritten(len, fill),
            None => vec![fill; len],
        }
    }

    /// A copy of `src` ([`Recycler::take_copy`]).
    pub fn take_copy(self, src: &[T]) -> Vec<T> {
        match self.0 {
            Some(p) => p.take_copy(src),
            None => src.to_vec(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reuses_allocations_up_to_its_bound() {
        let r = Recycler::new(1);
        let mut a: Vec<f32> = r.take();
        assert_eq!(a.capacity(), 0, "an empty list gives a fresh vector");
        a.extend([1.0; 1000]);
        let ptr = a.as_ptr();
        r.give(a);
        r.give(vec![2.0; 10]); // over the bound: dropped
        let b = r.take();
        assert!(b.is_empty() && b.capacity() >= 1000 && b.as_ptr() == ptr);
        assert_eq!(r.take().capacity(), 0, "the second vector was not kept");
        r.give(b);
        let filled = r.take_filled(3, 1.5);
        assert!(filled == [1.5; 3] && filled.as_ptr() == ptr, "filled in the recycled allocation");
        assert_eq!(r.take_copy(&[4.0, 5.0]), [4.0, 5.0]);
    }

    #[test]
    fn overwritten_buffers_take_the_best_fit() {
        let r = Recycler::new(4);
        for n in [100usize, 10, 1000] {
            r.give(Vec::<u8>::with_capacity(n));
        }
        assert_eq!(r.take_overwritten(50, 0).capacity(), 100, "smallest that holds 50");
        assert_eq!(r.take_overwritten(5000, 0).len(), 5000, "none holds it: the largest grows");
        assert_eq!(r.take_overwritten(1, 0).capacity(), 10, "the 1000 was taken above");
        for n in [100usize, 10] {
            r.give(Vec::<u8>::with_capacity(n));
        }
        assert_eq!(r.take_filled(50, 7).capacity(), 100, "filled: the smallest that holds 50");
        assert_eq!(r.take_copy(&[1, 2]).capacity(), 10, "copied: the smallest that holds 2");
    }
}
