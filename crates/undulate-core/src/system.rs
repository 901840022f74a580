//! The ODE system of a network: state layout, right-hand side and Jacobian.
//!
//! The state is laid out as `[v_0 .. v_{n-1}, w_0 .. w_{n-1}]` (all membrane potentials, then all
//! gates) rather than interleaved, so the per-neuron work runs over contiguous slices and
//! vectorises. Output files use the interleaved `V0_v, V0_w, ...` order; [`crate::Trajectory`]
//! does the translation.

use crate::coupling::Rectification;
use crate::isa::Isa;
use crate::network::Network;
use crate::neuron::{FhnForm, ModelKind, NeuronModel, NeuronParams};
use crate::ode::{OdeRhs, PiecewiseSmooth};
use crate::with_neuron_model;
use std::collections::BTreeMap;
use std::ops::Range;

#[derive(Debug, Clone, Copy)]
struct CompiledEdge {
    from: usize,
    to: usize,
    d: f64,
}

/// Couplings whose pre-synaptic neuron sits a fixed `offset` from the post-synaptic one, over a
/// contiguous run of post-synaptic neurons: `dv[i] += d[i - start] * g(v[i + offset] - v[i])`.
/// The chain's gap junctions (`V(k-1) -> Vk`, `D(k-1) -> Dk`) form one such band, which is
/// evaluated as a vector loop instead of one scattered update per edge. Neurons of the run with
/// no edge have `d = 0` and add exactly nothing.
#[derive(Debug, Clone)]
struct Band {
    offset: isize,
    start: usize,
    d: Vec<f64>,
}

/// Consecutive rectified edges `j..j + len` whose `from` and `to` both step by one neuron (the
/// chain's gap junctions): their switching functions `v_from - v_to` are one vector subtraction
/// of two contiguous slices instead of `len` scattered ones.
#[derive(Debug, Clone, Copy, PartialEq)]
struct SwitchRun {
    first: usize,
    from: usize,
    to: usize,
    len: usize,
}

/// The maximal [`SwitchRun`]s of `edges`, in edge order.
fn switch_runs(edges: &[CompiledEdge]) -> Vec<SwitchRun> {
    let mut runs: Vec<SwitchRun> = Vec::new();
    for (j, e) in edges.iter().enumerate() {
        match runs.last_mut() {
            Some(r) if r.from + r.len == e.from && r.to + r.len == e.to => r.len += 1,
            _ => runs.push(SwitchRun {
                first: j,
                from: e.from,
                to: e.to,
                len: 1,
            }),
        }
    }
    runs
}

/// Where `bands_of` put an edge: slot `i` of band `b`, or entry `r` of the rest.
#[derive(Debug, Clone, Copy)]
enum Slot {
    Band(usize, usize),
    Rest(usize),
}

/// Splits edges into bands (at least 4 edges filling at least half of their run) and the rest,
/// with where each edge went.
fn bands_of(edges: &[CompiledEdge]) -> (Vec<Band>, Vec<CompiledEdge>, Vec<Slot>) {
    let mut by_offset: BTreeMap<isize, Vec<usize>> = BTreeMap::new();
    let mut rest_first = Vec::new();
    for (j, e) in edges.iter().enumerate() {
        let group = by_offset
            .entry(e.from as isize - e.to as isize)
            .or_default();
        // A second edge onto the same neuron with the same offset cannot share the band slot.
        if group.iter().any(|&g| edges[g].to == e.to) {
            rest_first.push(j);
        } else {
            group.push(j);
        }
    }
    let mut bands = Vec::new();
    let mut rest = Vec::new();
    let mut slots = vec![Slot::Rest(0); edges.len()];
    let to_rest = |j: usize, rest: &mut Vec<CompiledEdge>, slots: &mut Vec<Slot>| {
        slots[j] = Slot::Rest(rest.len());
        rest.push(edges[j]);
    };
    for &j in &rest_first {
        to_rest(j, &mut rest, &mut slots);
    }
    for (offset, group) in by_offset {
        let lo = group.iter().map(|&j| edges[j].to).min().unwrap_or(0);
        let hi = group.iter().map(|&j| edges[j].to).max().unwrap_or(0);
        let len = hi + 1 - lo;
        if group.len() >= 4 && 2 * group.len() >= len {
            let mut d = vec![0.0; len];
            for &j in &group {
                d[edges[j].to - lo] = edges[j].d;
                slots[j] = Slot::Band(bands.len(), edges[j].to - lo);
            }
            bands.push(Band {
                offset,
                start: lo,
                d,
            });
        } else {
            for &j in &group {
                to_rest(j, &mut rest, &mut slots);
            }
        }
    }
    (bands, rest, slots)
}

/// A network compiled for fast evaluation of `dy/dt`.
///
/// ```
/// use undulate_core::{model::Model, network::Network, system::NetworkSystem, solver::OdeRhs};
/// let net = Network::from_model(&Model::paper()).unwrap();
/// let sys = NetworkSystem::new(&net);
/// assert_eq!(sys.dim(), 48);
/// let y = sys.pack(&net.initial_states(&Model::paper()));
/// let mut dy = vec![0.0; 48];
/// sys.rhs(0.0, &y, &mut dy);
/// // Body neurons start at rest; only pair 1, driven by the firing head pair, moves at once.
/// assert!(dy[4..24].iter().chain(&dy[26..]).all(|d| d.abs() < 1e-12));
/// assert!(dy[2] > 0.0 && dy[3] > 0.0);
/// ```
#[derive(Debug, Clone)]
pub struct NetworkSystem {
    /// Per-neuron arrays.
    per_neuron: PerNeuron,
    /// The couplings, in the views the evaluations use.
    edges: EdgeViews,
    /// The kinks and the modes' coefficient layout.
    modes: ModeLayout,
    isa: Isa,
}

/// Each neuron's parameters and names, and how the neurons' models are laid out.
#[derive(Debug, Clone)]
struct PerNeuron {
    n: usize,
    /// Maximal runs of consecutive neurons sharing a nonlinearity.
    runs: Vec<(Range<usize>, ModelKind)>,
    eps: Vec<f64>,
    gamma: Vec<f64>,
    alpha: Vec<f64>,
    drive: Vec<f64>,
    /// Each neuron's parameters, which the models not of FitzHugh-Nagumo form read.
    params: Vec<NeuronParams>,
    /// Whether every neuron is of FitzHugh-Nagumo form (then one loop over all neurons adds
    /// `drive - w` and forms `dw`).
    all_fhn_form: bool,
    /// The one model of a network whose neurons all share a smooth model of FitzHugh-Nagumo form
    /// (the paper's): then [`NetworkSystem::membrane_pass`] forms `f(v) + drive - w` and `dw` in
    /// one loop instead of two.
    fused: Option<ModelKind>,
    names: Vec<String>,
}

/// The couplings as the right-hand side and the single-neuron rates read them.
#[derive(Debug, Clone)]
struct EdgeViews {
    rectified: Vec<CompiledEdge>,
    plain: Vec<CompiledEdge>,
    /// The right-hand side's view of the edges: banded and scattered, rectified and plain.
    rect_bands: Vec<Band>,
    rect_rest: Vec<CompiledEdge>,
    plain_bands: Vec<Band>,
    plain_rest: Vec<CompiledEdge>,
    /// Each neuron's incoming couplings for [`NetworkSystem::membrane_rate`]: those into neuron
    /// `k` are `incoming[incoming_start[k]..incoming_start[k + 1]]`, rectified ones first, each
    /// kind in edge order (the order of the sum).
    incoming: Vec<(CompiledEdge, Rectification)>,
    incoming_start: Vec<usize>,
}

/// The switching functions and the modes: rectified runs, corners, and where each part of a mode's
/// coefficients starts.
#[derive(Debug, Clone)]
struct ModeLayout {
    /// The rectified edges as runs, for the switching functions.
    switch_runs: Vec<SwitchRun>,
    /// Neurons whose nonlinearity has corners ([`FhnForm::corners`], two each: the
    /// piecewise-linear Keener f at v = +-1), in neuron order.
    corners: Vec<usize>,
    /// Each of those neurons' corners, highest first, and how much the slope jumps there.
    corner_at: Vec<([f64; 2], f64)>,
    /// Each rectified edge's strength in a mode's coefficients ([`PiecewiseSmooth::mode_coefficients`]).
    mode_slots: Vec<usize>,
    /// Where each rectified band's strengths start in a mode's coefficients.
    band_base: Vec<usize>,
    /// Where the piecewise-linear neurons' clamps start in a mode's coefficients.
    corner_base: usize,
}

impl NetworkSystem {
    /// Compiles a network. Zero-strength edges are dropped: they add exactly nothing.
    pub fn new(net: &Network) -> Self {
        let c = net.compile();
        let n = c.structure.neurons;
        let runs: Vec<(Range<usize>, ModelKind)> = c
            .structure
            .kinds
            .iter()
            .map(|&(a, b, k)| (a..b, k))
            .collect();
        let edges = |list: &[(usize, usize)], d: &[f64]| -> Vec<CompiledEdge> {
            list.iter()
                .zip(d)
                .map(|(&(from, to), &d)| CompiledEdge { from, to, d })
                .collect()
        };
        let rectified = edges(&c.structure.rectified, &c.d_rectified);
        let plain = edges(&c.structure.plain, &c.d_plain);
        // Neurons whose f has corners: the models with corners have exactly two (a clamp).
        let corner_neurons: Vec<(usize, ([f64; 2], f64))> = net
            .neurons
            .iter()
            .enumerate()
            .filter_map(|(i, x)| {
                let m = x.params.model.fhn()?;
                match *m.corners() {
                    [] => None,
                    [hi, lo] => Some((i, ([hi, lo], m.corner_jump()))),
                    _ => unreachable!("a neuron model with corners has two (FhnForm::corners)"),
                }
            })
            .collect();
        let (rect_bands, rect_rest, rect_slots) = bands_of(&rectified);
        let (plain_bands, plain_rest, _) = bands_of(&plain);
        // A mode's coefficients: the rectified bands' strengths, band after band, then the
        // scattered rectified edges' strengths (each 0 where its rectifier is off), then a
        // (lo, hi) clamp per piecewise-linear neuron that fixes its segment.
        let mut band_base = Vec::new();
        let mut len = 0;
        for b in &rect_bands {
            band_base.push(len);
            len += b.d.len();
        }
        let rest_base = len;
        let mode_slots = rect_slots
            .iter()
            .map(|s| match *s {
                Slot::Band(b, i) => band_base[b] + i,
                Slot::Rest(r) => rest_base + r,
            })
            .collect();
        let corner_base = rest_base + rect_rest.len();
        // Incoming couplings by target (a counting sort, stable: rectified before plain, each in
        // edge order).
        let by_kind = || {
            let rect = rectified.iter().map(|e| (*e, Rectification::Rectified));
            rect.chain(plain.iter().map(|e| (*e, Rectification::Plain)))
        };
        let mut incoming_start = vec![0; n + 1];
        for (e, _) in by_kind() {
            incoming_start[e.to + 1] += 1;
        }
        for k in 0..n {
            incoming_start[k + 1] += incoming_start[k];
        }
        let mut next = incoming_start.clone();
        let mut incoming = by_kind().collect::<Vec<_>>();
        for (e, r) in by_kind() {
            incoming[next[e.to]] = (e, r);
            next[e.to] += 1;
        }
        let all_fhn_form = runs.iter().all(|(_, m)| m.fhn().is_some());
        let fused = match runs.as_slice() {
            [(r, m)] if *r == (0..n) && m.fhn().is_some_and(|f| f.corners().is_empty()) => Some(*m),
            _ => None,
        };
        let switch_runs = switch_runs(&rectified);
        NetworkSystem {
            per_neuron: PerNeuron {
                n,
                runs,
                eps: c.epsilon,
                gamma: c.gamma,
                alpha: c.alpha,
                drive: c.drive,
                params: c.params,
                all_fhn_form,
                fused,
                names: net.neurons.iter().map(|x| x.name.clone()).collect(),
            },
            edges: EdgeViews {
                rectified,
                plain,
                rect_bands,
                rect_rest,
                plain_bands,
                plain_rest,
                incoming,
                incoming_start,
            },
            modes: ModeLayout {
                switch_runs,
                corners: corner_neurons.iter().map(|&(i, _)| i).collect(),
                corner_at: corner_neurons.iter().map(|&(_, c)| c).collect(),
                mode_slots,
                band_base,
                corner_base,
            },
            isa: Isa::detect(),
        }
    }

    /// The same system evaluated on instruction-set path `isa` ([`Isa::detect`] by default), or
    /// `None` where this CPU lacks it. All paths give the same bits; this exists for tests and
    /// benchmarks.
    pub fn with_isa(mut self, isa: Isa) -> Option<Self> {
        Isa::available().contains(&isa).then(|| {
            self.isa = isa;
            self
        })
    }

    /// `dv/dt` of neuron `k` alone, with the membrane potentials read through `v` and `k`'s gate
    /// `w_k`: the same sum as [`OdeRhs::rhs`] (up to the order of the coupling terms), for
    /// analyses that need one neuron's rate at a few samples without assembling whole states.
    pub fn membrane_rate(&self, k: usize, v: &dyn Fn(usize) -> f64, w_k: f64) -> f64 {
        let vk = v(k);
        let mut dv = match self.per_neuron.runs.iter().find(|(r, _)| r.contains(&k)) {
            // For the FitzHugh-Nagumo form `f(v) + (drive - w)`, as in the right-hand side.
            Some((_, m)) => {
                m.nonlinearity()
                    .rates(
                        &self.per_neuron.params[k],
                        vk,
                        w_k,
                        self.per_neuron.drive[k],
                    )
                    .0
            }
            None => return f64::NAN,
        };
        // Each neuron's couplings are indexed by target: a crossing search calls this twice per
        // firing, and scanning every edge for the few into `k` was most of its cost.
        for (e, r) in
            &self.edges.incoming[self.edges.incoming_start[k]..self.edges.incoming_start[k + 1]]
        {
            dv += match r {
                Rectification::Rectified => e.d * (v(e.from) - vk).max(0.0),
                Rectification::Plain => e.d * (v(e.from) - vk),
            };
        }
        dv
    }

    /// Number of neurons.
    pub fn neurons(&self) -> usize {
        self.per_neuron.n
    }

    /// Packs per-neuron `(v, w)` into the state layout.
    pub fn pack(&self, states: &[(f64, f64)]) -> Vec<f64> {
        let mut y = vec![0.0; 2 * self.per_neuron.n];
        for (i, (v, w)) in states.iter().enumerate() {
            y[i] = *v;
            y[self.per_neuron.n + i] = *w;
        }
        y
    }

    /// The Jacobian `d(dy/dt)/dy` at `y`, dense row-major `dim x dim`. The rectifier contributes a
    /// step (its derivative is `D` while `v_pre > v_post`, else 0).
    pub fn jacobian(&self, y: &[f64], jac: &mut [f64]) {
        let n = self.per_neuron.n;
        let dim = 2 * n;
        jac.iter_mut().for_each(|x| *x = 0.0);
        let (v, _) = y.split_at(n);
        // The FitzHugh-Nagumo-form neurons' df; the others' whole blocks follow.
        for (r, m) in &self.per_neuron.runs {
            if let Some(f) = m.fhn() {
                for i in r.clone() {
                    jac[i * dim + i] = f.df(v[i]);
                }
            }
        }
        for i in 0..n {
            jac[i * dim + n + i] = -1.0;
            jac[(n + i) * dim + i] = self.per_neuron.eps[i];
            jac[(n + i) * dim + n + i] = -self.per_neuron.eps[i] * self.per_neuron.gamma[i];
        }
        for (i, j) in self.other_form_jacobians(y) {
            jac[i * dim + i] = j[0][0];
            jac[i * dim + n + i] = j[0][1];
            jac[(n + i) * dim + i] = j[1][0];
            jac[(n + i) * dim + n + i] = j[1][1];
        }
        for (edges, kind) in [
            (&self.edges.rectified, Rectification::Rectified),
            (&self.edges.plain, Rectification::Plain),
        ] {
            for e in edges {
                let s = kind.slope(e.d, v[e.from], v[e.to]);
                jac[e.to * dim + e.from] += s;
                jac[e.to * dim + e.to] -= s;
            }
        }
    }

    /// The neurons not of FitzHugh-Nagumo form with the Jacobian of their rates at `y`.
    fn other_form_jacobians<'a>(
        &'a self,
        y: &'a [f64],
    ) -> impl Iterator<Item = (usize, [[f64; 2]; 2])> + 'a {
        let n = self.per_neuron.n;
        self.per_neuron
            .runs
            .iter()
            .filter(|(_, m)| m.fhn().is_none())
            .flat_map(move |(r, m)| {
                r.clone().map(move |i| {
                    let p = &self.per_neuron.params[i];
                    (i, m.nonlinearity().jacobian(p, y[i], y[n + i]))
                })
            })
    }

    /// The Jacobian-vector product `J(y) u` without forming `J` (for variational equations).
    pub fn jacobian_times(&self, y: &[f64], u: &[f64], out: &mut [f64]) {
        let n = self.per_neuron.n;
        let (v, _) = y.split_at(n);
        let (uv, uw) = u.split_at(n);
        let (ov, ow) = out.split_at_mut(n);
        // The FitzHugh-Nagumo-form neurons' rows; the others' follow.
        for (r, m) in &self.per_neuron.runs {
            if let Some(f) = m.fhn() {
                for i in r.clone() {
                    ov[i] = f.df(v[i]) * uv[i] - uw[i];
                }
            }
        }
        for i in 0..n {
            ow[i] = self.per_neuron.eps[i] * (uv[i] - self.per_neuron.gamma[i] * uw[i]);
        }
        for (i, j) in self.other_form_jacobians(y) {
            ov[i] = j[0][0] * uv[i] + j[0][1] * uw[i];
            ow[i] = j[1][0] * uv[i] + j[1][1] * uw[i];
        }
        for (edges, kind) in [
            (&self.edges.rectified, Rectification::Rectified),
            (&self.edges.plain, Rectification::Plain),
        ] {
            for e in edges {
                ov[e.to] += kind.slope(e.d, v[e.from], v[e.to]) * (uv[e.from] - uv[e.to]);
            }
        }
    }
}

/// `out[i] = f(v[i])`, statically dispatched so that it inlines into the vector loop.
#[inline(always)]
fn nonlinearity<M: FhnForm>(m: &M, v: &[f64], out: &mut [f64]) {
    for (o, &x) in out.iter_mut().zip(v) {
        *o = m.f(x);
    }
}

/// `(dv, dw)` of the neurons `r` of a model not of FitzHugh-Nagumo form, through its
/// [`NeuronModel::rates`], with their constant drive; the couplings are added after. Out of line:
/// it calls the platform's transcendental functions, which gain nothing from the vector loop.
#[inline(never)]
#[allow(clippy::too_many_arguments)]
fn rates<M: NeuronModel>(
    m: &M,
    r: Range<usize>,
    params: &[NeuronParams],
    drive: &[f64],
    v: &[f64],
    w: &[f64],
    dv: &mut [f64],
    dw: &mut [f64],
) {
    for i in r {
        (dv[i], dw[i]) = m.rates(&params[i], v[i], w[i], drive[i]);
    }
}

/// `dv[i] += d[i - start] * g(v[i + offset] - v[i])` over a band, with the band's strengths `d`
/// (its own, or a mode's).
#[inline(always)]
fn band(b: &Band, d: &[f64], v: &[f64], dv: &mut [f64], rectified: bool) {
    let len = b.d.len();
    // In range by construction: every slot of the band is an edge's `to`, or lies between two,
    // and `to + offset` is that edge's `from`; both are neurons of the network.
    let pre_start = (b.start as isize + b.offset) as usize;
    let (post, pre) = (&v[b.start..b.start + len], &v[pre_start..pre_start + len]);
    let out = &mut dv[b.start..b.start + len];
    let d = &d[..len];
    for i in 0..len {
        let diff = pre[i] - post[i];
        out[i] += d[i] * if rectified { diff.max(0.0) } else { diff };
    }
}

/// `$sys.$method(args)` on the system's instruction-set path: the method (`#[inline(always)]`)
/// compiled once more inside an AVX-512 and an AVX2 function, so that its loops vectorise for
/// that path; elsewhere, or on the baseline path, the plain call.
macro_rules! on_its_isa {
    ($sys:ident.$method:ident($($arg:ident: $ty:ty),*)) => {{
        #[cfg(target_arch = "x86_64")]
        {
            #[target_feature(enable = "avx512f")]
            fn avx512(sys: &NetworkSystem, $($arg: $ty),*) {
                sys.$method($($arg),*)
            }
            #[target_feature(enable = "avx2")]
            fn avx2(sys: &NetworkSystem, $($arg: $ty),*) {
                sys.$method($($arg),*)
            }
            match $sys.isa {
                // SAFETY: `isa` comes from `Isa::detect` or `with_isa`, so the CPU has these
                // instructions.
                Isa::Avx512 => return unsafe { avx512($sys, $($arg),*) },
                // SAFETY: as above.
                Isa::Avx2 => return unsafe { avx2($sys, $($arg),*) },
                Isa::Baseline => {}
            }
        }
        $sys.$method($($arg),*)
    }};
}

impl NetworkSystem {
    #[inline(always)]
    fn rhs_impl(&self, y: &[f64], dy: &mut [f64]) {
        self.rhs_with(y, None, dy)
    }

    /// The right-hand side, or with `mode` its field in that mode ([`PiecewiseSmooth::rhs_mode`]): each
    /// rectifier a plain coupling of strength `d` or 0, each piecewise-linear neuron clamped to
    /// its segment, so that where the mode's signs hold both give the same bits. Inlined into
    /// each caller, which passes a constant `None` or `Some`, so each gets its own loops.
    #[inline(always)]
    fn rhs_with(&self, y: &[f64], mode: Option<&[f64]>, dy: &mut [f64]) {
        let n = self.per_neuron.n;
        let (v, w) = y.split_at(n);
        let (dv, dw) = dy.split_at_mut(n);
        let (w, dw) = (&w[..n], &mut dw[..n]);
        if let Some(kind) = self.per_neuron.fused {
            with_neuron_model!(
                kind,
                fhn = |nm| self.membrane_pass(nm, v, w, dv, dw),
                other = |_nm| unreachable!("a fused network's model is of FitzHugh-Nagumo form")
            );
        } else {
            for (r, m) in &self.per_neuron.runs {
                with_neuron_model!(
                    *m,
                    fhn = |nm| {
                        let (vr, o) = (&v[r.clone()], &mut dv[r.clone()]);
                        match mode {
                            Some(coef) if !nm.corners().is_empty() => {
                                self.segment_mode(nm, r.start, vr, coef, o)
                            }
                            _ => nonlinearity(nm, vr, o),
                        }
                    },
                    other = |_nm| ()
                )
            }
            let (eps, gamma, alpha, drive) = (
                &self.per_neuron.eps[..n],
                &self.per_neuron.gamma[..n],
                &self.per_neuron.alpha[..n],
                &self.per_neuron.drive[..n],
            );
            if self.per_neuron.all_fhn_form {
                for i in 0..n {
                    dv[i] += drive[i] - w[i];
                    dw[i] = eps[i] * (v[i] - gamma[i] * w[i] + alpha[i]);
                }
            } else {
                for (r, m) in &self.per_neuron.runs {
                    with_neuron_model!(
                        *m,
                        fhn = |_nm| {
                            for i in r.clone() {
                                dv[i] += drive[i] - w[i];
                                dw[i] = eps[i] * (v[i] - gamma[i] * w[i] + alpha[i]);
                            }
                        },
                        other = |nm| {
                            rates(nm, r.clone(), &self.per_neuron.params, drive, v, w, dv, dw)
                        }
                    )
                }
            }
        }
        match mode {
            None => {
                for b in &self.edges.rect_bands {
                    band(b, &b.d, v, dv, true);
                }
                for e in &self.edges.rect_rest {
                    // from, to < n by construction (indices of the network's neurons).
                    dv[e.to] += e.d * (v[e.from] - v[e.to]).max(0.0);
                }
            }
            Some(coef) => {
                for (b, &base) in self.edges.rect_bands.iter().zip(&self.modes.band_base) {
                    band(b, &coef[base..base + b.d.len()], v, dv, false);
                }
                let rest = &coef[self.modes.corner_base - self.edges.rect_rest.len()..];
                for (e, &d) in self.edges.rect_rest.iter().zip(rest) {
                    dv[e.to] += d * (v[e.from] - v[e.to]);
                }
            }
        }
        for b in &self.edges.plain_bands {
            band(b, &b.d, v, dv, false);
        }
        for e in &self.edges.plain_rest {
            dv[e.to] += e.d * (v[e.from] - v[e.to]);
        }
    }
}

impl NetworkSystem {
    #[inline(always)]
    fn rhs_mode_impl(&self, y: &[f64], coef: &[f64], dy: &mut [f64]) {
        self.rhs_with(y, Some(coef), dy)
    }

    /// The switching functions: `v_from - v_to` of each rectified edge (run by run), then
    /// `v - corner` of each piecewise-linear neuron's two corners. Each value is one subtraction,
    /// so every path gives the same bits.
    #[inline(always)]
    fn switching_impl(&self, y: &[f64], g: &mut [f64]) {
        let v = &y[..self.per_neuron.n];
        let r = self.edges.rectified.len();
        for run in &self.modes.switch_runs {
            // In range by construction: the run's edges are edges of the network.
            let out = &mut g[run.first..run.first + run.len];
            let pre = &v[run.from..run.from + run.len];
            let post = &v[run.to..run.to + run.len];
            for i in 0..run.len {
                out[i] = pre[i] - post[i];
            }
        }
        for (j, (&i, ([hi, lo], _))) in self
            .modes
            .corners
            .iter()
            .zip(&self.modes.corner_at)
            .enumerate()
        {
            g[r + 2 * j] = v[i] - hi;
            g[r + 2 * j + 1] = v[i] - lo;
        }
    }

    /// The membrane pass of a network whose neurons share one smooth model of FitzHugh-Nagumo
    /// form ([`NetworkSystem::fused`]): `dv = f(v) + (drive - w)` and
    /// `dw = eps (v - gamma w + alpha)` in one loop. Each value is the same expression, in the
    /// same order, as the general layout's two passes form it, so both give the same bits.
    #[inline(always)]
    fn membrane_pass<M: FhnForm>(
        &self,
        m: &M,
        v: &[f64],
        w: &[f64],
        dv: &mut [f64],
        dw: &mut [f64],
    ) {
        let n = self.per_neuron.n;
        // Every slice cut to the neurons up front, so that the loop carries no bounds checks
        // and vectorises.
        let (v, w, drive) = (&v[..n], &w[..n], &self.per_neuron.drive[..n]);
        let (eps, gamma, alpha) = (
            &self.per_neuron.eps[..n],
            &self.per_neuron.gamma[..n],
            &self.per_neuron.alpha[..n],
        );
        let (dv, dw) = (&mut dv[..n], &mut dw[..n]);
        for i in 0..n {
            dv[i] = m.f(v[i]) + (drive[i] - w[i]);
            dw[i] = eps[i] * (v[i] - gamma[i] * w[i] + alpha[i]);
        }
    }

    /// The piecewise-linear `f` of the consecutive neurons from `first` (values `v`) on their
    /// mode's segments. Out of line: inlined, it slowed the cubic neurons' loop beside it.
    #[inline(never)]
    fn segment_mode<M: FhnForm>(
        &self,
        m: &M,
        first: usize,
        v: &[f64],
        coef: &[f64],
        out: &mut [f64],
    ) {
        // The run's neurons are consecutive neurons with corners, so their clamps are
        // consecutive too.
        let base = self.modes.corner_base + 2 * self.modes.corners.partition_point(|&c| c < first);
        let clamps = &coef[base..base + 2 * v.len()];
        for (i, (o, &x)) in out.iter_mut().zip(v).enumerate() {
            // f with its clamp to the corners replaced by the segment's: [-inf, inf] on the
            // middle one, a point on the outer ones.
            *o = m.f_clamped(x, clamps[2 * i], clamps[2 * i + 1]);
        }
    }
}

impl OdeRhs for NetworkSystem {
    fn dim(&self) -> usize {
        2 * self.per_neuron.n
    }

    fn rhs(&self, _t: f64, y: &[f64], dy: &mut [f64]) {
        on_its_isa!(self.rhs_impl(y: &[f64], dy: &mut [f64]))
    }

    fn piecewise(&self) -> Option<&dyn PiecewiseSmooth> {
        Some(self)
    }

    fn component_name(&self, i: usize) -> String {
        if i < self.per_neuron.n {
            format!("{} (v)", self.per_neuron.names[i])
        } else {
            format!("{} (w)", self.per_neuron.names[i - self.per_neuron.n])
        }
    }
}

impl PiecewiseSmooth for NetworkSystem {
    fn switching_count(&self) -> usize {
        self.edges.rectified.len() + 2 * self.modes.corners.len()
    }

    fn switching(&self, y: &[f64], g: &mut [f64]) {
        on_its_isa!(self.switching_impl(y: &[f64], g: &mut [f64]))
    }

    fn mode_len(&self) -> usize {
        self.modes.corner_base + 2 * self.modes.corners.len()
    }

    fn mode_coefficients(&self, positive: &[bool], coef: &mut [f64]) {
        // Band slots without an edge stay 0.
        coef.fill(0.0);
        for ((e, &slot), &on) in self
            .edges
            .rectified
            .iter()
            .zip(&self.modes.mode_slots)
            .zip(positive)
        {
            coef[slot] = if on { e.d } else { 0.0 };
        }
        let r = self.edges.rectified.len();
        for (j, &([c_hi, c_lo], _)) in self.modes.corner_at.iter().enumerate() {
            // Switching functions v - c_hi and v - c_lo: above the upper corner, between, below.
            let (lo, hi) = match (positive[r + 2 * j], positive[r + 2 * j + 1]) {
                (true, _) => (c_hi, c_hi),
                (false, true) => (f64::NEG_INFINITY, f64::INFINITY),
                (false, false) => (c_lo, c_lo),
            };
            coef[self.modes.corner_base + 2 * j] = lo;
            coef[self.modes.corner_base + 2 * j + 1] = hi;
        }
    }

    fn rhs_mode(&self, _t: f64, y: &[f64], coef: &[f64], dy: &mut [f64]) {
        on_its_isa!(self.rhs_mode_impl(y: &[f64], coef: &[f64], dy: &mut [f64]))
    }

    fn kink_sizes(&self, size: &mut [f64], component: &mut [usize]) {
        let r = self.edges.rectified.len();
        for (j, e) in self.edges.rectified.iter().enumerate() {
            size[j] = e.d.abs();
            component[j] = e.to;
        }
        for (j, (&i, &(_, jump))) in self
            .modes
            .corners
            .iter()
            .zip(&self.modes.corner_at)
            .enumerate()
        {
            for s in [r + 2 * j, r + 2 * j + 1] {
                size[s] = jump;
                component[s] = i;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Model;

    /// The banded right-hand side equals the plain per-edge sum, and every instruction-set path
    /// gives the same bits.
    #[test]
    fn banded_rhs_matches_the_edge_sum_on_every_path() {
        let model = Model::from_toml_str(
            "[coupling]\nbody_inhibition = -0.05\ndrive = 0.01\n[network]\npairs = 7\n",
            "t",
            &[] as &[&str],
        )
        .unwrap();
        let net = Network::from_model(&model).unwrap();
        let sys = NetworkSystem::new(&net);
        assert!(
            !sys.edges.rect_bands.is_empty(),
            "the chain's gap junctions form a band"
        );
        let n = sys.neurons();
        let y: Vec<f64> = (0..2 * n)
            .map(|i| ((i * 37 % 11) as f64 - 5.0) * 0.31 + 0.017 * i as f64)
            .collect();
        let mut expected = vec![0.0; 2 * n];
        for i in 0..n {
            let p = &net.neurons[i];
            let f = p
                .params
                .model
                .fhn()
                .expect("the chain's neurons are of FitzHugh-Nagumo form");
            expected[i] = f.f(y[i]) - y[n + i] + p.drive;
            expected[n + i] =
                p.params.epsilon * (y[i] - p.params.gamma * y[n + i] + p.params.alpha);
        }
        for e in &net.edges {
            expected[e.to] += e.rectification.current(e.strength, y[e.from], y[e.to]);
        }
        for k in 0..n {
            let rate = sys.membrane_rate(k, &|j| y[j], y[n + k]);
            assert!((rate - expected[k]).abs() < 1e-14, "rate of {k}");
        }
        // Rectified and plain couplings into the same neurons, in mixed edge order: the rates
        // add rectified ones first, as the right-hand side does.
        let mixed = Model::from_toml_str(
            r#"
[network]
pairs = 3
[[network.edges]]
from = "V2"
to = "V1"
D = 0.0312345
rectified = false
[[network.edges]]
from = "D0"
to = "V1"
D = 0.0234567
[[network.edges]]
from = "V1"
to = "D2"
D = -0.04
rectified = false
"#,
            "t",
            &[] as &[&str],
        )
        .unwrap();
        let net_m = Network::from_model(&mixed).unwrap();
        let sys_m = NetworkSystem::new(&net_m);
        let m = sys_m.neurons();
        // Many states, V1 (index 2) lowest so that every coupling into it is on: a sum in another
        // order rounds differently in some of them.
        for trial in 0..200 {
            let ym: Vec<f64> = (0..2 * m)
                .map(|i| {
                    #[allow(
                        clippy::approx_constant,
                        reason = "an arbitrary multiplier, not 1/sqrt(2)"
                    )]
                    let x = ((i * 31 + trial * 17) as f64 * 0.7071).sin();
                    if i == 2 { -1.5 + 0.1 * x } else { x }
                })
                .collect();
            let mut dy = vec![0.0; 2 * m];
            sys_m.rhs(0.0, &ym, &mut dy);
            for k in 0..m {
                let rate = sys_m.membrane_rate(k, &|j| ym[j], ym[m + k]);
                assert_eq!(rate.to_bits(), dy[k].to_bits(), "mixed rate of {k}");
            }
        }
        let mut first: Option<Vec<f64>> = None;
        for isa in Isa::available() {
            let sys = sys.clone().with_isa(isa).unwrap();
            let mut dy = vec![0.0; 2 * n];
            sys.rhs(0.0, &y, &mut dy);
            for i in 0..2 * n {
                assert!(
                    (dy[i] - expected[i]).abs() < 1e-14,
                    "{i}: {} vs {}",
                    dy[i],
                    expected[i]
                );
            }
            match &first {
                None => first = Some(dy),
                Some(f) => assert_eq!(f, &dy, "{} differs", isa.name()),
            }
        }
    }

    /// The fused membrane pass gives the general layout's bits, with and without a mode, on
    /// every path: the paper's chain, plain coupling, extra edges, inhibition and drive.
    #[test]
    fn the_fused_membrane_pass_gives_the_general_layouts_bits() {
        for toml in [
            "",
            "[coupling]\nrectified = false\n",
            "[coupling]\nbody_inhibition = -0.05\ndrive = 0.01\n[network]\npairs = 7\n",
            "[network]\npairs = 6\n[[network.edges]]\nfrom = \"V4\"\nto = \"D1\"\nD = 0.02\n\
             [[network.edges]]\nfrom = \"D5\"\nto = \"V5\"\nD = -0.03\nrectified = false\n",
        ] {
            let model = Model::from_toml_str(toml, "t", &[] as &[&str]).unwrap();
            let net = Network::from_model(&model).unwrap();
            for isa in Isa::available() {
                let fused = NetworkSystem::new(&net).with_isa(isa).unwrap();
                assert!(fused.per_neuron.fused.is_some(), "{toml}");
                let mut general = fused.clone();
                general.per_neuron.fused = None;
                let n = fused.neurons();
                let mut positive = vec![false; fused.switching_count()];
                let mut coef = vec![0.0; fused.mode_len()];
                for k in 0..5 {
                    let y: Vec<f64> = (0..2 * n)
                        .map(|i| ((i * 37 + k * 11) % 23) as f64 * 0.13 - 1.4 + 0.001 * k as f64)
                        .collect();
                    let (mut a, mut b) = (vec![0.0; 2 * n], vec![0.0; 2 * n]);
                    fused.rhs(0.0, &y, &mut a);
                    general.rhs(0.0, &y, &mut b);
                    assert_eq!(a, b, "{toml} on {}", isa.name());
                    for (j, p) in positive.iter_mut().enumerate() {
                        *p = (j + k) % 3 != 0;
                    }
                    fused.mode_coefficients(&positive, &mut coef);
                    fused.rhs_mode(0.0, &y, &coef, &mut a);
                    general.rhs_mode(0.0, &y, &coef, &mut b);
                    assert_eq!(a, b, "{toml} on {} in a mode", isa.name());
                }
            }
        }
        // Piecewise-linear neurons (corners) take the general layout.
        let keener =
            Model::from_toml_str("[neurons.body]\nmodel = \"keener\"\n", "t", &[] as &[&str])
                .unwrap();
        assert!(
            NetworkSystem::new(&Network::from_model(&keener).unwrap())
                .per_neuron
                .fused
                .is_none()
        );
    }

    /// The paper's chain: the head's two edges, then the descending gap junctions as one run
    /// (`V(k-1) -> Vk` and `D(k-1) -> Dk` interleave, so `from` and `to` step by one together).
    #[test]
    fn the_chains_switching_functions_are_one_run() {
        let net = Network::from_model(&Model::paper()).unwrap();
        let sys = NetworkSystem::new(&net);
        let lens: Vec<usize> = sys.modes.switch_runs.iter().map(|r| r.len).collect();
        assert_eq!(lens.iter().sum::<usize>(), sys.edges.rectified.len());
        assert_eq!(
            *lens.last().unwrap(),
            sys.edges.rectified.len() - 2,
            "{:?}",
            sys.modes.switch_runs
        );
    }

    /// The switching functions are `v_from - v_to` of every rectified edge in
    /// the edge list's order, then `v -+ 1` of every piecewise-linear neuron.
    #[test]
    fn switching_functions_follow_the_edge_list() {
        for toml in [
            "[network]\npairs = 6\n",
            "[coupling]\nbody_inhibition = -0.05\n[network]\npairs = 6\n[neurons.body]\nmodel = \"keener\"\n",
            // Extra edges after the chain's, each a run of its own.
            "[network]\npairs = 6\n[[network.edges]]\nfrom = \"V4\"\nto = \"D1\"\nD = 0.02\n\
             [[network.edges]]\nfrom = \"D5\"\nto = \"V5\"\nD = 0.03\n",
        ] {
            let model = Model::from_toml_str(toml, "t", &[] as &[&str]).unwrap();
            let net = Network::from_model(&model).unwrap();
            let sys = NetworkSystem::new(&net);
            let n = sys.neurons();
            let y: Vec<f64> = (0..2 * n)
                .map(|i| ((i * 29 % 13) as f64 - 6.0) * 0.17)
                .collect();
            let mut expected: Vec<f64> = net
                .edges
                .iter()
                .filter(|e| e.rectification == Rectification::Rectified && e.strength != 0.0)
                .map(|e| y[e.from] - y[e.to])
                .collect();
            for (i, neuron) in net.neurons.iter().enumerate() {
                if neuron.params.model == ModelKind::Keener {
                    expected.extend([y[i] - 1.0, y[i] + 1.0]);
                }
            }
            for isa in Isa::available() {
                let sys = NetworkSystem::new(&net).with_isa(isa).unwrap();
                let mut g = vec![f64::NAN; sys.switching_count()];
                sys.switching(&y, &mut g);
                assert_eq!(g, expected, "{toml} on {}", isa.name());
            }
        }
    }

    /// In the mode given by the switching functions' own signs, the mode's field is the
    /// right-hand side itself (on every instruction-set path); flipping one rectifier's mode
    /// changes exactly its target's rate. Kink sizes name each function's strength and target.
    #[test]
    fn a_mode_is_the_right_hand_side_where_its_signs_hold() {
        for toml in [
            "[network]\npairs = 6\n",
            "[coupling]\nbody_inhibition = -0.05\ndrive = 0.01\n[network]\npairs = 7\n\
             [neurons.body]\nmodel = \"keener\"\n",
            "[neurons.head]\nmodel = \"keener\"\n[network]\npairs = 3\n\
             [[network.edges]]\nfrom = \"V2\"\nto = \"V0\"\nD = 0.03\n",
        ] {
            let model = Model::from_toml_str(toml, "t", &[] as &[&str]).unwrap();
            let net = Network::from_model(&model).unwrap();
            let n = net.neurons.len();
            let mut state = 0x2545_f491_4f6c_dd1du64;
            for _ in 0..50 {
                let y: Vec<f64> = (0..2 * n)
                    .map(|_| {
                        state ^= state << 13;
                        state ^= state >> 7;
                        state ^= state << 17;
                        -2.5 + 5.0 * (state >> 11) as f64 / (1u64 << 53) as f64
                    })
                    .collect();
                for isa in Isa::available() {
                    let sys = NetworkSystem::new(&net).with_isa(isa).unwrap();
                    let nsw = sys.switching_count();
                    let mut g = vec![0.0; nsw];
                    sys.switching(&y, &mut g);
                    let positive: Vec<bool> = g.iter().map(|&x| x > 0.0).collect();
                    let mut coef = vec![f64::NAN; sys.mode_len()];
                    sys.mode_coefficients(&positive, &mut coef);
                    let (mut f, mut fm) = (vec![0.0; 2 * n], vec![0.0; 2 * n]);
                    sys.rhs(0.0, &y, &mut f);
                    sys.rhs_mode(0.0, &y, &coef, &mut fm);
                    assert_eq!(f, fm, "{toml} on {}", isa.name());
                    // The first rectifier flipped: only its target's rate moves, by D * g.
                    let (mut size, mut comp) = (vec![0.0; nsw], vec![0; nsw]);
                    sys.kink_sizes(&mut size, &mut comp);
                    let e = &sys.edges.rectified[0];
                    assert_eq!((size[0], comp[0]), (e.d.abs(), e.to));
                    let mut flipped = positive.clone();
                    flipped[0] = !flipped[0];
                    sys.mode_coefficients(&flipped, &mut coef);
                    sys.rhs_mode(0.0, &y, &coef, &mut fm);
                    for i in 0..2 * n {
                        let expected = if i == e.to {
                            f[i] + if flipped[0] { e.d * g[0] } else { -e.d * g[0] }
                        } else {
                            f[i]
                        };
                        assert!(
                            (fm[i] - expected).abs() <= 1e-14 * (1.0 + expected.abs()),
                            "{toml}: component {i}: {} vs {expected}",
                            fm[i]
                        );
                    }
                }
            }
        }
    }

    /// A network mixing FitzHugh-Nagumo head neurons with Morris-Lecar body neurons: the
    /// Jacobian (dense and as products) against central differences of the right-hand side, and
    /// each neuron's membrane rate against the right-hand side's `dv`.
    #[test]
    fn a_mixed_network_with_morris_lecar_has_its_jacobian_and_membrane_rates() {
        let model = Model::from_toml_str(
            "[coupling]\nbody_inhibition = -0.005\n[network]\npairs = 3\n\
             [neurons.body]\nmodel = \"morris_lecar\"\n[neurons.body.morris_lecar]\ni_app = 70.0\n",
            "t",
            &[] as &[&str],
        )
        .unwrap();
        let net = Network::from_model(&model).unwrap();
        let n = net.neurons.len();
        for isa in Isa::available() {
            let sys = NetworkSystem::new(&net).with_isa(isa).unwrap();
            let dim = sys.dim();
            // Head potentials near 1, body potentials in mV, gates in (0, 1): away from kinks.
            let y: Vec<f64> = (0..dim)
                .map(|i| {
                    let k = i % n;
                    let x = ((i * 37 % 11) as f64 - 5.0) * 0.21 + 0.013 * i as f64;
                    match (k < 2, i < n) {
                        (true, _) => x,
                        (false, true) => -40.0 + 9.0 * x + 3.1 * k as f64,
                        (false, false) => 0.3 + 0.1 * x,
                    }
                })
                .collect();
            let mut dy = vec![0.0; dim];
            sys.rhs(0.0, &y, &mut dy);
            for k in 0..n {
                assert_eq!(
                    sys.membrane_rate(k, &|j| y[j], y[n + k]).to_bits(),
                    dy[k].to_bits()
                );
            }
            assert_jacobian_and_jvp(
                &sys,
                &y,
                1e-6,
                |fd| 1e-6 * (1.0 + fd.abs()),
                |x| 1e-12 * (1.0 + x.abs()),
            );
        }
    }

    #[test]
    fn jacobian_matches_finite_differences_and_jvp() {
        let model = Model::from_toml_str(
            "[coupling]\nbody_inhibition = -0.05\n[network]\npairs = 3\n",
            "t",
            &[] as &[&str],
        )
        .unwrap();
        let net = Network::from_model(&model).unwrap();
        let sys = NetworkSystem::new(&net);
        let dim = sys.dim();
        // A state away from the rectifier's kinks.
        let y: Vec<f64> = (0..dim)
            .map(|i| ((i * 37 % 11) as f64 - 5.0) * 0.21 + 0.013 * i as f64)
            .collect();
        assert_jacobian_and_jvp(&sys, &y, 1e-7, |_| 1e-6, |_| 1e-12);
    }

    /// `sys`'s Jacobian at `y` against central differences of its right-hand side (step `h`,
    /// tolerance `tol(fd)` for a difference quotient `fd`), and its Jacobian-vector product
    /// against the dense Jacobian (tolerance `jvp_tol(x)` for a dense product `x`).
    fn assert_jacobian_and_jvp(
        sys: &NetworkSystem,
        y: &[f64],
        h: f64,
        tol: impl Fn(f64) -> f64,
        jvp_tol: impl Fn(f64) -> f64,
    ) {
        let dim = sys.dim();
        let mut jac = vec![0.0; dim * dim];
        sys.jacobian(y, &mut jac);
        for j in 0..dim {
            let (mut yp, mut ym) = (y.to_vec(), y.to_vec());
            yp[j] += h;
            ym[j] -= h;
            let (mut fp, mut fm) = (vec![0.0; dim], vec![0.0; dim]);
            sys.rhs(0.0, &yp, &mut fp);
            sys.rhs(0.0, &ym, &mut fm);
            for i in 0..dim {
                let fd = (fp[i] - fm[i]) / (2.0 * h);
                assert!(
                    (fd - jac[i * dim + j]).abs() < tol(fd),
                    "J[{i},{j}] = {} vs {fd}",
                    jac[i * dim + j]
                );
            }
        }
        let u: Vec<f64> = (0..dim).map(|i| (i as f64 * 0.7).sin()).collect();
        let mut ju = vec![0.0; dim];
        sys.jacobian_times(y, &u, &mut ju);
        for i in 0..dim {
            let dense: f64 = (0..dim).map(|j| jac[i * dim + j] * u[j]).sum();
            assert!((dense - ju[i]).abs() < jvp_tol(dense));
        }
    }
}
