//! ngspice netlists of a [`CircuitNetwork`], and running them in ngspice's batch mode.
//!
//! Op-amps are behavioural voltage sources (`B` elements) that compute the ideal closed-loop output
//! clipped at the swing: U1 `clip(G V)`, U2 and the coupling followers `clip(x)`, the inverters
//! `clip(-x)`. Resistors, capacitors and the diodes (`.model DCOUP D(IS N RS)`) are real SPICE
//! elements. The transient starts from the capacitors' `IC=` values (`uic`), prints every membrane
//! node with `wrdata` on a uniform grid (`.options interp`), and quits.
//!
//! Node names, per unit `x` (lower-cased): `v_x` membrane, `a_x` U1 output, `p_x` U2 + input,
//! `f_x` U2 output, `b_x` bias; per stage `k`: `o_k` follower/inverter output, `d_k` between R_c and
//! the diode.

use crate::network::{CircuitNetwork, StageKind};
use undulate_core::foreign::{check_word, comment_line};
use undulate_core::model::InhibitoryDiode;
use undulate_core::output::fmt_float;

/// Boltzmann constant over the elementary charge (V/K), for the diode temperature.
const K_OVER_Q: f64 = 8.617333262e-5;

/// What to simulate and where the data go.
#[derive(Debug, Clone, PartialEq)]
pub struct Transient {
    /// Stop time (s).
    pub t_stop: f64,
    /// Output samples (uniform, both ends).
    pub samples: usize,
    /// Initial state `[V.., u..]` (V).
    pub y0: Vec<f64>,
    /// File that `wrdata` writes (relative to ngspice's working folder, or absolute).
    pub data_file: String,
}

fn node(prefix: &str, name: &str) -> String {
    let clean: String = name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() {
                c.to_ascii_lowercase()
            } else {
                '_'
            }
        })
        .collect();
    format!("{prefix}_{clean}")
}

fn num(x: f64) -> String {
    fmt_float(x)
}

/// The netlist text. `title` becomes the first line (ngspice ignores it as a title), with every
/// line break and control character made a space; the data file, a word of ngspice's control
/// language (`wrdata FILE`), must pass [`check_data_file`], so that no string can add a line (an
/// ngspice command such as `shell`) to the netlist.
pub fn netlist(net: &CircuitNetwork, tr: &Transient, title: &str) -> Result<String, SpiceError> {
    check_data_file(&tr.data_file)?;
    let c = &net.components;
    let n = net.units.len();
    let vs = num(c.vsat);
    let clip = |expr: String| format!("V = min(max({expr}, -{vs}), {vs})");
    let mut s = String::new();
    s.push_str(&format!("* {}\n", comment_line(title)));
    s.push_str(&format!(
        "* {} Keener op-amp neuron unit(s), {} coupling stage(s). Op-amps: ideal closed-loop behavioural sources\n\
         * clipped at +-{} V (supply +-{} V). U1 gain G = {} (divider rf/rg).\n",
        n,
        net.stages.len(),
        vs,
        num(c.supply),
        num(c.gain)
    ));
    for (i, u) in net.units.iter().enumerate() {
        let (v, a, p, f, b) = (
            node("v", &u.name),
            node("a", &u.name),
            node("p", &u.name),
            node("f", &u.name),
            node("b", &u.name),
        );
        let tag = node("", &u.name);
        s.push_str(&format!("\n* unit {} (Vb = {} V)\n", u.name, num(u.vb)));
        s.push_str(&format!(
            "C1{tag} {v} 0 {} IC={}\n",
            num(c.c1),
            num(tr.y0[i])
        ));
        s.push_str(&format!(
            "BU1{tag} {a} 0 {}\n",
            clip(format!("{}*V({v})", num(c.gain)))
        ));
        s.push_str(&format!("R3{tag} {a} {v} {}\n", num(c.r3)));
        s.push_str(&format!(
            "C2{tag} {v} {p} {} IC={}\n",
            num(c.c2),
            num(tr.y0[n + i])
        ));
        s.push_str(&format!("R4{tag} {p} {b} {}\n", num(c.r4)));
        s.push_str(&format!("VB{tag} {b} 0 DC {}\n", num(u.vb)));
        s.push_str(&format!("BU2{tag} {f} 0 {}\n", clip(format!("V({p})"))));
        s.push_str(&format!("R1{tag} {f} {v} {}\n", num(c.r1)));
    }
    for (k, st) in net.stages.iter().enumerate() {
        let (from, to) = (&net.units[st.from].name, &net.units[st.to].name);
        let (vf, vt) = (node("v", from), node("v", to));
        let (o, d) = (format!("o_{k}"), format!("d_{k}"));
        let kind = match st.kind {
            StageKind::Excitatory => "excitatory: follower",
            StageKind::Inhibitory => "inhibitory: follower + unity inverter",
        };
        s.push_str(&format!(
            "\n* stage {k}: {from} -> {to}, {kind}, R_c = {} ohm{}\n",
            num(st.r_c),
            if st.diode { ", diode" } else { "" }
        ));
        let input = match st.kind {
            StageKind::Excitatory => format!("V({vf})"),
            StageKind::Inhibitory => format!("-V({vf})"),
        };
        s.push_str(&format!("BS{k} {o} 0 {}\n", clip(input)));
        if !st.diode {
            s.push_str(&format!("RC{k} {o} {vt} {}\n", num(st.r_c)));
            continue;
        }
        s.push_str(&format!("RC{k} {o} {d} {}\n", num(st.r_c)));
        match (st.kind, net.inhibitory_diode) {
            (StageKind::Inhibitory, InhibitoryDiode::OutOfDriven) => {
                s.push_str(&format!("DC{k} {vt} {d} DCOUP\n"))
            }
            _ => s.push_str(&format!("DC{k} {d} {vt} DCOUP\n")),
        }
    }
    let temp_c = net.diode.vt / K_OVER_Q - 273.15;
    s.push_str(&format!(
        "\n.model DCOUP D(IS={} N={} RS={})\n",
        num(net.diode.is),
        num(net.diode.n),
        num(net.diode.rs)
    ));
    let step = tr.t_stop / (tr.samples - 1) as f64;
    s.push_str(&format!(
        ".options TEMP={temp_c:.4} TNOM={temp_c:.4} RELTOL=1e-6 VNTOL=1e-7 ABSTOL=1e-13 INTERP\n"
    ));
    s.push_str(&format!(
        ".tran {} {} 0 {} uic\n",
        num(step),
        num(tr.t_stop),
        num(step)
    ));
    s.push_str(".control\nset wr_singlescale\nset wr_vecnames\nrun\n");
    let vecs: Vec<String> = net
        .units
        .iter()
        .map(|u| format!("v({})", node("v", &u.name)))
        .collect();
    s.push_str(&format!("wrdata {} {}\n", tr.data_file, vecs.join(" ")));
    s.push_str("quit\n.endc\n.end\n");
    Ok(s)
}

/// Checks the file that ngspice's `wrdata` is to write ([`undulate_core::foreign::check_word`]):
/// the error names it and says why it is refused.
pub fn check_data_file(name: &str) -> Result<(), SpiceError> {
    check_word(name).map_err(|reason| SpiceError::Unsafe {
        what: "the data file",
        value: name.to_string(),
        reason,
    })
}

/// Node voltages that ngspice wrote: a time column and one column per unit.
#[derive(Debug, Clone, PartialEq)]
pub struct SpiceData {
    /// Times (s).
    pub t: Vec<f64>,
    /// Column names after the time (`v(v_v0)`, ...).
    pub names: Vec<String>,
    /// One series per column.
    pub columns: Vec<Vec<f64>>,
}

/// Why ngspice could not be run or its output read.
#[derive(Debug, thiserror::Error)]
pub enum SpiceError {
    /// No `ngspice` on the PATH.
    #[error("ngspice not found on PATH (Debian package `ngspice`)")]
    NotFound,
    /// Files could not be written or read.
    #[error("{0}")]
    Io(String),
    /// ngspice failed.
    #[error("ngspice failed ({status}): {tail}")]
    Failed {
        /// Exit status.
        status: String,
        /// The end of its output.
        tail: String,
    },
    /// A string cannot be written into a netlist as it is.
    #[error("{what} {value:?} cannot go into a netlist: {reason}")]
    Unsafe {
        /// What the string is.
        what: &'static str,
        /// The string.
        value: String,
        /// Why.
        reason: undulate_core::foreign::WordError,
    },
    /// The data file has an unexpected shape.
    #[error("{file}:{line}: {reason}")]
    Parse {
        /// The data file.
        file: String,
        /// 1-based line.
        line: usize,
        /// What is wrong.
        reason: String,
    },
}

/// The `ngspice` executable on the PATH, if any.
pub fn ngspice_path() -> Option<std::path::PathBuf> {
    let path = std::env::var_os("PATH")?;
    std::env::split_paths(&path)
        .map(|d| d.join("ngspice"))
        .find(|p| p.is_file())
}

/// Writes the netlist into `dir`, runs `ngspice -b` there and reads the data it wrote.
pub fn run_ngspice(
    net: &CircuitNetwork,
    tr: &Transient,
    dir: &std::path::Path,
) -> Result<SpiceData, SpiceError> {
    let exe = ngspice_path().ok_or(SpiceError::NotFound)?;
    let mut tr = tr.clone();
    tr.data_file = "undulate_circuit.data".into();
    let cir = dir.join("undulate_circuit.cir");
    std::fs::write(&cir, netlist(net, &tr, "undulate cross-check")?)
        .map_err(|e| SpiceError::Io(format!("cannot write {}: {e}", cir.display())))?;
    let out = std::process::Command::new(exe)
        .arg("-b")
        .arg("undulate_circuit.cir")
        .current_dir(dir)
        .output()
        .map_err(|e| SpiceError::Io(format!("cannot start ngspice: {e}")))?;
    let data = dir.join(&tr.data_file);
    if !out.status.success() || !data.is_file() {
        let all = format!(
            "{}{}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        );
        let tail: String = all
            .lines()
            .rev()
            .take(8)
            .collect::<Vec<_>>()
            .into_iter()
            .rev()
            .collect::<Vec<_>>()
            .join(" | ");
        return Err(SpiceError::Failed {
            status: out.status.to_string(),
            tail,
        });
    }
    let text = std::fs::read_to_string(&data)
        .map_err(|e| SpiceError::Io(format!("cannot read {}: {e}", data.display())))?;
    parse_wrdata(&text, &data.display().to_string())
}

/// Parses ngspice `wrdata` output written with `wr_singlescale` and `wr_vecnames`.
pub fn parse_wrdata(text: &str, file: &str) -> Result<SpiceData, SpiceError> {
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty());
    let (_, head) = lines.next().ok_or_else(|| SpiceError::Parse {
        file: file.into(),
        line: 1,
        reason: "empty".into(),
    })?;
    let names: Vec<String> = head
        .split_whitespace()
        .skip(1)
        .map(str::to_string)
        .collect();
    let mut data = SpiceData {
        t: Vec::new(),
        names,
        columns: Vec::new(),
    };
    data.columns = vec![Vec::new(); data.names.len()];
    for (i, l) in lines {
        let vals: Result<Vec<f64>, _> = l.split_whitespace().map(str::parse::<f64>).collect();
        let vals = vals.map_err(|e| SpiceError::Parse {
            file: file.into(),
            line: i + 1,
            reason: e.to_string(),
        })?;
        if vals.len() != data.names.len() + 1 {
            return Err(SpiceError::Parse {
                file: file.into(),
                line: i + 1,
                reason: format!("{} values, expected {}", vals.len(), data.names.len() + 1),
            });
        }
        data.t.push(vals[0]);
        for (c, v) in data.columns.iter_mut().zip(&vals[1..]) {
            c.push(*v);
        }
    }
    Ok(data)
}

/// The transient a model asks for: `circuit.t_stop` (0 = 10 R4 C2 of the chosen build),
/// `circuit.samples`, starting from [`CircuitNetwork::initial_state`].
pub fn model_transient(
    net: &CircuitNetwork,
    model: &undulate_core::Model,
    data_file: &str,
) -> Transient {
    let c = &model.circuit;
    let t_stop = if c.t_stop > 0.0 {
        c.t_stop
    } else {
        10.0 * net.components.slow_time()
    };
    Transient {
        t_stop,
        samples: c.samples,
        y0: net.initial_state(model),
        data_file: data_file.to_string(),
    }
}
