//! How a frame's rows are shared out over threads. The pipeline, which
//! owns the threads, chooses; kernels call [`Rows::for_each`] and never
//! branch on it themselves.

use rayon::prelude::*;

/// How a frame's rows are shared out.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Rows {
    /// Over rayon's pool, so one frame uses every core (a library caller
    /// with one frame).
    #[default]
    Parallel,
    /// In order on the calling thread: for a caller that already works on a
    /// frame per core (the pipeline), where splitting the rows again only
    /// adds scheduling (docs/bench.md).
    Sequential,
}

impl Rows {
    /// `f(y, row)` for each `row_len`-long row of `data`.
    pub fn for_each<T: Send>(
        self,
        data: &mut [T],
        row_len: usize,
        f: impl Fn(usize, &mut [T]) + Sync + Send,
    ) {
        let row_len = row_len.max(1);
        match self {
            Rows::Parallel => data.par_chunks_mut(row_len).enumerate().for_each(|(y, row)| f(y, row)),
            Rows::Sequential => data.chunks_mut(row_len).enumerate().for_each(|(y, row)| f(y, row)),
        }
    }

    /// `f(scratch, y, row)` for each row of `data`, with a working `scratch`
    /// from `init` per thread (one in all when sequential).
    pub fn for_each_init<T: Send, S>(
        self,
        data: &mut [T],
        row_len: usize,
        init: impl Fn() -> S + Sync + Send,
        f: impl Fn(&mut S, usize, &mut [T]) + Sync + Send,
    ) {
        let row_len = row_len.max(1);
        match self {
            Rows::Parallel => {
                data.par_chunks_mut(row_len).enumerate().for_each_init(&init, |s, (y, row)| f(s, y, row))
            }
            Rows::Sequential => {
                let mut s = init();
                data.chunks_mut(row_len).enumerate().for_each(|(y, row)| f(&mut s, y, row));
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn both_ways_visit_every_row_once_with_its_index() {
        for rows in [Rows::Parallel, Rows::Sequential] {
            let mut data = vec![0usize; 7 * 5];
            rows.for_each(&mut data, 7, |y, row| row.iter_mut().for_each(|v| *v += y + 1));
            let want: Vec<usize> = (0..35).map(|i| i / 7 + 1).collect();
            assert_eq!(data, want, "{rows:?}");
            rows.for_each_init(&mut data, 7, || 10, |s, y, row| row[0] = *s + y);
            assert_eq!((data[0], data[28]), (10, 14), "{rows:?}");
        }
    }
}
