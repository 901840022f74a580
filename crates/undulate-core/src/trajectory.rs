//! Trajectories: the sampled states of a network solve, by neuron.

use crate::network::Network;
use crate::solver::{Samples, SolveStats};

/// The membrane potential and gate of every neuron on the uniform grid.
///
/// Stored column by column (one contiguous series per state variable), since every later stage
/// (muscles, wave metrics, figures) reads whole series of one neuron.
#[derive(Debug, Clone, PartialEq)]
pub struct Trajectory {
    /// Sample times.
    pub t: Vec<f64>,
    /// Neuron names in network order.
    pub names: Vec<String>,
    /// `2n` columns of `t.len()` values: `v` of neurons `0..n`, then `w` of neurons `0..n`.
    columns: Vec<f64>,
    /// What the solve cost.
    pub stats: SolveStats,
}

impl Trajectory {
    /// Builds a trajectory from the samples of a [`crate::system::NetworkSystem`] solve, or of
    /// a system whose state starts with the network's (such as an elastic body's closed loop:
    /// the first `2n` components of each sample are read).
    pub fn from_samples(net: &Network, samples: &Samples) -> Self {
        let n = net.neurons.len();
        let m = samples.grid.samples;
        debug_assert!(samples.dim >= 2 * n);
        let dim = 2 * n;
        let stride = samples.dim;
        let mut columns = vec![0.0; dim * m];
        // Transposed in blocks of samples, so that the rows being read and the stretch of each
        // column being written both stay in cache (a plain row-by-row scatter misses on every
        // write once a column is longer than a few pages).
        const BLOCK: usize = 64;
        let rows = &samples.y[..stride * m];
        for i0 in (0..m).step_by(BLOCK) {
            let i1 = (i0 + BLOCK).min(m);
            for c in 0..dim {
                let col = &mut columns[c * m + i0..c * m + i1];
                for (k, x) in col.iter_mut().enumerate() {
                    *x = rows[(i0 + k) * stride + c];
                }
            }
        }
        Trajectory {
            t: samples.grid.times(),
            names: net.neurons.iter().map(|x| x.name.clone()).collect(),
            columns,
            stats: samples.stats,
        }
    }

    /// Builds a trajectory from per-neuron series (for tests, readers and other integrators).
    pub fn from_series(t: Vec<f64>, names: Vec<String>, v: &[Vec<f64>], w: &[Vec<f64>]) -> Self {
        let mut columns = Vec::with_capacity(2 * names.len() * t.len());
        for s in v.iter().chain(w) {
            assert_eq!(s.len(), t.len(), "every series needs one value per sample");
            columns.extend_from_slice(s);
        }
        Trajectory {
            t,
            names,
            columns,
            stats: SolveStats::default(),
        }
    }

    /// Builds a trajectory from states already in columns: `columns[i * t.len() + j]` is component
    /// `i` (`v` of neurons `0..n`, then `w`) at sample `j`. Takes the buffer as it is, without a
    /// copy (the sweep's ensemble integrator writes this layout); [`Trajectory::into_parts`] gives
    /// it back for reuse.
    ///
    /// # Panics
    /// If `columns` does not hold `2 * names.len() * t.len()` values.
    ///
    /// ```
    /// use undulate_core::trajectory::Trajectory;
    /// let traj = Trajectory::from_columns(
    ///     vec![0.0, 1.0],
    ///     vec!["V0".into()],
    ///     vec![0.5, 0.6, -0.1, -0.2],
    ///     Default::default(),
    /// );
    /// assert_eq!(traj.v(0), &[0.5, 0.6]);
    /// assert_eq!(traj.w(0), &[-0.1, -0.2]);
    /// let (t, columns) = traj.into_parts();
    /// assert_eq!((t.len(), columns.len()), (2, 4));
    /// ```
    pub fn from_columns(
        t: Vec<f64>,
        names: Vec<String>,
        columns: Vec<f64>,
        stats: SolveStats,
    ) -> Self {
        assert_eq!(
            columns.len(),
            2 * names.len() * t.len(),
            "two columns per neuron, one value per sample"
        );
        Trajectory {
            t,
            names,
            columns,
            stats,
        }
    }

    /// The sample times and the column buffer (as [`Trajectory::from_columns`] takes them), for
    /// reuse.
    pub fn into_parts(self) -> (Vec<f64>, Vec<f64>) {
        (self.t, self.columns)
    }

    /// Number of neurons.
    pub fn neurons(&self) -> usize {
        self.names.len()
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.t.len()
    }

    /// True when there are no samples.
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    /// Membrane potential series of neuron `k`.
    #[inline]
    pub fn v(&self, k: usize) -> &[f64] {
        let m = self.t.len();
        &self.columns[k * m..(k + 1) * m]
    }

    /// Gate series of neuron `k`.
    #[inline]
    pub fn w(&self, k: usize) -> &[f64] {
        let m = self.t.len();
        let n = self.names.len();
        &self.columns[(n + k) * m..(n + k + 1) * m]
    }

    /// Index of the neuron called `name`.
    pub fn index_of(&self, name: &str) -> Option<usize> {
        self.names.iter().position(|n| n == name)
    }

    /// The series of a column named as in the CSV header (`V3_v`, `D0_w`, or `t`).
    pub fn column(&self, name: &str) -> Option<&[f64]> {
        if name == "t" {
            return Some(&self.t);
        }
        let (neuron, var) = name.rsplit_once('_')?;
        let k = self.index_of(neuron)?;
        match var {
            "v" => Some(self.v(k)),
            "w" => Some(self.w(k)),
            _ => None,
        }
    }

    /// Header of the CSV output: `t,V0_v,V0_w,D0_v,D0_w,...`.
    pub fn header(&self) -> Vec<String> {
        std::iter::once("t".to_string())
            .chain(
                self.names
                    .iter()
                    .flat_map(|n| [format!("{n}_v"), format!("{n}_w")]),
            )
            .collect()
    }

    /// Row `i` in header order (`t` first, then `v, w` per neuron).
    pub fn row(&self, i: usize) -> Vec<f64> {
        self.row_values(i).collect()
    }

    /// [`Trajectory::row`]'s values read in place, for writers that need no `Vec` per row.
    pub fn row_values(&self, i: usize) -> impl Iterator<Item = f64> + '_ {
        std::iter::once(self.t[i])
            .chain((0..self.neurons()).flat_map(move |k| [self.v(k)[i], self.w(k)[i]]))
    }
}
