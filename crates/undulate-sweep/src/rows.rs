//! A sweep's rows: the [`RowSchema`] built once from the spec, and the row of one run computed
//! from its integration and wave metrics.
//!
//! A row has, in this order (the canonical order of [`table::column_order`], a public contract
//! of the Parquet and CSV outputs):
//!
//! * identity: `run`, `seed`, every swept parameter in spec order, `lesion` (when the spec has
//!   lesions), `replicate` (when it has noise replicates);
//! * outcome: `error` (null for a run that worked), `steps`, `rejected_steps`, and with
//!   `[metrics] lyapunov` either `lyapunov_std_error` or `lyapunov_error`;
//! * metrics: `undulate_analysis`'s wave metrics flattened ([`crate::metrics`]): one column
//!   per field, per neuron and per pair (`pairs.3.lag`).
//!
//! The identity and outcome columns and their types follow from the spec alone. The metric
//! columns follow from each run's network (`network.pairs` may be a swept parameter, so runs of
//! one sweep can have different numbers of pairs) and exist only where some run has them (a
//! sweep whose every run failed has none): a table of rows has the union of its rows' columns,
//! in the schema's order.
//!
//! [`table::column_order`]: crate::table::column_order

use crate::spec::{RunPoint, Spec, Value};
use crate::table::{Cell, Kind, Table, column_order, union_schema};
use undulate_analysis::gait::BodyWave;
use undulate_analysis::wave::{WaveMetrics, WaveOptions};
use undulate_body::{BodyError, Simulated};
use undulate_core::model::Model;
use undulate_core::network::Network;
use undulate_core::solver::{SolveError, SolveStats};
use undulate_core::trajectory::Trajectory;

/// The row of one run: `(column, value)` pairs, identity first.
pub type Row = Vec<(String, Cell)>;

/// The columns of a sweep's rows, built once from its spec.
#[derive(Debug, Clone, PartialEq)]
pub struct RowSchema {
    /// The swept parameters, in spec order (their columns follow `seed`).
    pub parameters: Vec<String>,
    /// Whether rows have a `lesion` column.
    pub lesion: bool,
    /// Whether rows have a `replicate` column.
    pub replicate: bool,
    /// Whether rows measure the largest Lyapunov exponent (`lyapunov_max`, and
    /// `lyapunov_std_error` or `lyapunov_error`).
    pub lyapunov: bool,
    /// The spec's lesions' names, by index: the values of the `lesion` column.
    pub lesion_names: Vec<String>,
    /// The options of the wave analysis every row's metrics come from.
    pub wave: WaveOptions,
}

impl RowSchema {
    /// The schema of `spec`'s rows: what its rows need of the spec, kept, so that rows are
    /// made from the schema and the run alone.
    pub fn of(spec: &Spec) -> RowSchema {
        RowSchema {
            parameters: spec.parameter_keys(),
            lesion: !spec.lesions.is_empty(),
            replicate: spec.noise.replicates > 1,
            lyapunov: spec.metrics.lyapunov,
            lesion_names: spec.lesions.iter().map(|l| l.name.clone()).collect(),
            wave: spec.metrics.wave,
        }
    }

    /// The `lesion` column's value of a run: its lesion's name, or `intact`.
    fn lesion_name(&self, p: &RunPoint) -> String {
        p.lesion
            .map(|i| self.lesion_names[i].clone())
            .unwrap_or_else(|| "intact".to_string())
    }

    /// The identity cells of a run.
    pub fn identity(&self, p: &RunPoint) -> Row {
        let mut cells = vec![
            ("run".to_string(), Cell::U64(p.index)),
            ("seed".to_string(), Cell::U64(p.seed)),
        ];
        cells.extend(p.params.iter().map(|(k, v)| (k.clone(), value_cell(v))));
        if self.lesion {
            cells.push(("lesion".into(), Cell::Str(self.lesion_name(p))));
        }
        if self.replicate {
            cells.push(("replicate".into(), Cell::U64(p.replicate)));
        }
        cells
    }

    /// The row of a run that could not be set up (its model or lesion is invalid).
    pub fn failed(&self, p: &RunPoint, error: String) -> Row {
        let mut cells = self.identity(p);
        cells.push(("error".into(), Cell::Str(error)));
        cells
    }

    /// The row of an integrated run: its identity, its solver statistics and its metrics.
    pub fn measured(&self, run: &Measured<'_>) -> Row {
        let outcome = run.result.as_ref().map(|traj| {
            (
                traj.stats,
                WaveMetrics::from_run(traj, run.network, &run.model.muscles, &self.wave),
            )
        });
        self.with_metrics(run.point, run.model, run.network, run.y0, outcome)
    }

    /// The row of an integrated run whose wave metrics are already computed (by the online path:
    /// [`undulate_analysis::online`]): the run (as in [`Measured`]) and its solver statistics
    /// and metrics, or why the integrator gave up. The same cells in the same order as
    /// [`RowSchema::measured`].
    pub fn with_metrics(
        &self,
        point: &RunPoint,
        model: &Model,
        network: &Network,
        y0: &[f64],
        outcome: Result<(SolveStats, WaveMetrics), &SolveError>,
    ) -> Row {
        let mut cells = self.identity(point);
        let (stats, mut m) = match outcome {
            Err(e) => {
                cells.push(("error".into(), Cell::Str(e.to_string())));
                return cells;
            }
            Ok(x) => x,
        };
        cells.push(("error".into(), Cell::Null));
        cells.push(("steps".into(), Cell::U64(stats.steps as u64)));
        cells.push((
            "rejected_steps".into(),
            Cell::U64(stats.rejected_steps as u64),
        ));
        if self.lyapunov {
            let opts = undulate_analysis::lyapunov::BenettinOptions::default();
            match undulate_analysis::closed_loop::model_spectrum(
                model,
                network,
                y0,
                &opts,
                &undulate_core::progress::Silent,
            ) {
                Ok((s, _)) => {
                    m.lyapunov_max = s.exponents.first().copied();
                    cells.push((
                        "lyapunov_std_error".into(),
                        s.std_error.first().map_or(Cell::Null, |x| Cell::F64(*x)),
                    ));
                }
                Err(e) => cells.push(("lyapunov_error".into(), Cell::Str(e.to_string()))),
            }
        }
        cells.extend(crate::metrics::cells(&m));
        cells
    }

    /// The row of a run of [`undulate_body::Simulation`] (any body), or why it failed: the wave
    /// metrics of its neurons as [`RowSchema::measured`] gives them, and for an elastic body what
    /// `undulate analyze` reports of the body: the `locomotion` object
    /// ([`report::locomotion_of`]) and the body's own curvature wave ([`BodyWave`]), flattened to
    /// `locomotion.speed_mm_per_s`, `body_wave.frequency_hz`, `body_wave.curvature_amplitude.3`,
    /// ... (seconds per unit: `environment.seconds_per_unit`).
    ///
    /// [`report::locomotion_of`]: undulate_analysis::report::locomotion_of
    pub fn simulated(
        &self,
        point: &RunPoint,
        model: &Model,
        y0: &[f64],
        result: Result<&Simulated, &BodyError>,
    ) -> Row {
        let sim = match result {
            Ok(s) => s,
            Err(e) => {
                let mut cells = self.identity(point);
                cells.push(("error".into(), Cell::Str(e.to_string())));
                return cells;
            }
        };
        let run = &sim.run;
        let m = WaveMetrics::from_run(&run.trajectory, &run.network, &model.muscles, &self.wave);
        let stats = run.trajectory.stats;
        let Some(body) = &sim.body else {
            return self.with_metrics(point, model, &run.network, y0, Ok((stats, m)));
        };
        let t_min = m.window[0];
        let secs = model.environment.seconds_per_unit;
        let frame_step = undulate_analysis::report::ReportOptions::default().frame_step;
        let locomotion =
            undulate_analysis::report::locomotion_of(model, sim, &m, t_min, secs, frame_step);
        let wave = BodyWave::of_run(body, t_min, secs);
        let mut cells = self.with_metrics(point, model, &run.network, y0, Ok((stats, m)));
        match locomotion.map(serde_json::to_value) {
            Ok(Ok(v)) => crate::metrics::flatten("locomotion", &v, &mut cells),
            Ok(Err(e)) => cells.push(("locomotion_error".into(), Cell::Str(e.to_string()))),
            Err(e) => cells.push(("locomotion_error".into(), Cell::Str(e.to_string()))),
        }
        match serde_json::to_value(&wave) {
            Ok(v) => crate::metrics::flatten("body_wave", &v, &mut cells),
            Err(e) => cells.push(("body_wave_error".into(), Cell::Str(e.to_string()))),
        }
        cells
    }

    /// Rows as a table: the union of their columns (types widened as [`Table::push_row`] does),
    /// in the schema's order.
    pub fn table(&self, rows: impl IntoIterator<Item = Row>) -> Table {
        let mut table = Table::default();
        for r in rows {
            table.push_row(r);
        }
        table.sort_columns(&self.parameters);
        table
    }

    /// The columns of several tables together, types widened, in the schema's order.
    pub fn union<'a>(
        &self,
        columns: impl IntoIterator<Item = &'a [(String, Kind)]>,
    ) -> Vec<(String, Kind)> {
        union_schema(columns, &self.parameters)
    }

    /// The schema's order of two column names.
    pub fn order(&self) -> impl Fn(&str, &str) -> std::cmp::Ordering + '_ {
        column_order(&self.parameters)
    }
}

/// An integrated run, for [`RowSchema::measured`].
pub struct Measured<'a> {
    /// Which run.
    pub point: &'a RunPoint,
    /// Its model (the muscles' filter, the integrator for the Lyapunov exponent).
    pub model: &'a Model,
    /// Its network, lesions applied.
    pub network: &'a Network,
    /// Its initial state.
    pub y0: &'a [f64],
    /// Its trajectory, or why the integrator gave up.
    pub result: &'a Result<Trajectory, SolveError>,
}

/// Whether a row records an error (a run that failed).
pub fn is_failure(row: &Row) -> bool {
    row.iter().any(|(k, c)| k == "error" && *c != Cell::Null)
}

fn value_cell(v: &Value) -> Cell {
    match v {
        Value::Float(x) => Cell::F64(*x),
        Value::Int(i) => Cell::I64(*i),
        Value::Bool(b) => Cell::Bool(*b),
        Value::Str(s) => Cell::Str(s.clone()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_schema_follows_the_spec() {
        let text = "[noise]\nstrength = 0.01\nreplicates = 2\n[parameters]\n\"coupling.gap\" = [0.05]\n\"network.pairs\" = [4, 6]\n[[lesions]]\nname = \"cut\"\nremove_gap_below = 2\n";
        let spec = Spec::parse(text, "s.toml", None).unwrap();
        let schema = RowSchema::of(&spec);
        assert_eq!(schema.parameters, ["coupling.gap", "network.pairs"]);
        assert!(schema.lesion && schema.replicate && !schema.lyapunov);
        let p = spec.run(1);
        let names: Vec<String> = schema
            .failed(&p, "bad".into())
            .into_iter()
            .map(|c| c.0)
            .collect();
        assert_eq!(
            names,
            [
                "run",
                "seed",
                "coupling.gap",
                "network.pairs",
                "lesion",
                "replicate",
                "error"
            ]
        );
        let t = schema.table([schema.failed(&p, "bad".into())]);
        assert_eq!(t.columns[3], ("network.pairs".to_string(), Kind::I64));
        assert!(is_failure(&schema.failed(&p, "bad".into())));
    }
}
