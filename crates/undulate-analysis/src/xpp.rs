//! XPPAUT export: any network as an `.ode` file, so users get XPPAUT's phase planes and AUTO's
//! continuation of the same equations undulate solves.
//!
//! XPPAUT's names are case-insensitive and short, so the state variables are numbered: neuron `i`
//! (network order) has `v<i>` and `w<i>`; a comment line maps each number to the neuron's name.
//! Every neuron gets its own parameters (for the FitzHugh-Nagumo form `eps<i>`, `gam<i>`,
//! `alf<i>`; for Morris-Lecar `cm<i>`, `gl<i>`, `gca<i>`, ...: the model's
//! `XppExport::xpp_neuron`) and `drv<i>`, and every coupling `d<k>`, so AUTO can continue in any
//! of them. The rectified coupling is
//! `d * max(v_pre - v_post, 0)` exactly as in `undulate_core::coupling`; the piecewise-linear
//! `f` is written `(2/3) (2 max(-1, min(1, v)) - v)`.

use std::fmt::Write as _;
use undulate_core::coupling::Rectification;
use undulate_core::model::Model;
use undulate_core::network::Network;
use undulate_core::output::fmt_float;

/// How XPPAUT should integrate when run (`@` options).
#[derive(Debug, Clone, PartialEq)]
pub struct XppOptions {
    /// Start time.
    pub t0: f64,
    /// Total integration time.
    pub total: f64,
    /// Output step (and the step of fixed-step methods).
    pub dt: f64,
    /// XPPAUT method name (`cvode`, `dp83`, `stiff`, `rungekutta`, ...).
    pub method: String,
    /// Relative tolerance of adaptive methods.
    pub tol: f64,
    /// Absolute tolerance of adaptive methods.
    pub atol: f64,
}

impl XppOptions {
    /// The model's own time span and grid, integrated by CVODE at tight tolerances.
    pub fn from_model(model: &Model) -> XppOptions {
        XppOptions {
            t0: model.simulation.t_start,
            total: model.simulation.t_end - model.simulation.t_start,
            dt: model.simulation.dt(),
            method: "cvode".into(),
            tol: 1e-10,
            atol: 1e-10,
        }
    }
}

/// The `.ode` text of `net` started from `initial` (`(v, w)` per neuron, network order).
///
/// ```
/// use undulate_core::{Model, Network};
/// use undulate_analysis::xpp::{ode_file, XppOptions};
/// let model = Model::paper();
/// let net = Network::from_model(&model).unwrap();
/// let text = ode_file(&net, &net.initial_states(&model), &XppOptions::from_model(&model), "default model");
/// assert!(text.contains("v0'=") && text.contains("max(v1-v0,0)") && text.trim_end().ends_with("done"));
/// ```
pub fn ode_file(net: &Network, initial: &[(f64, f64)], opts: &XppOptions, source: &str) -> String {
    let f = fmt_float;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "# XPPAUT model of an undulate network, written by undulate {} from {}",
        undulate_core::VERSION,
        undulate_core::foreign::comment_line(source)
    );
    // The FitzHugh-Nagumo form's equations head every file; each other form's follow, once.
    let mut forms = vec![undulate_core::neuron::fhn_form::XPP_FORM];
    for n in &net.neurons {
        let form = n.params.nonlinearity().xpp_form();
        if !forms.contains(&form) {
            forms.push(form);
        }
    }
    for form in forms {
        let _ = writeln!(s, "# {form}");
    }
    let _ = writeln!(
        s,
        "# Run: xppaut FILE.ode (interactive) or xppaut FILE.ode -silent (writes output.dat)."
    );
    for (i, n) in net.neurons.iter().enumerate() {
        let _ = writeln!(
            s,
            "# v{i}, w{i}: neuron {} (class {}, f = {})",
            n.name, n.class, n.params.model
        );
    }
    let equations: Vec<_> = net
        .neurons
        .iter()
        .enumerate()
        .map(|(i, n)| n.params.nonlinearity().xpp_neuron(&n.params, i))
        .collect();
    for (i, (n, eq)) in net.neurons.iter().zip(&equations).enumerate() {
        let pars: Vec<String> = eq
            .pars
            .iter()
            .map(|(name, x)| format!("{name}={}", f(*x)))
            .chain([format!("drv{i}={}", f(n.drive))])
            .collect();
        // A few per line: XPPAUT limits line length.
        for chunk in pars.chunks(7) {
            let _ = writeln!(s, "par {}", chunk.join(", "));
        }
    }
    // Coupling strengths, grouped a few per line (XPPAUT limits line length).
    let strengths: Vec<String> = net
        .edges
        .iter()
        .enumerate()
        .map(|(k, e)| format!("d{k}={}", f(e.strength)))
        .collect();
    for chunk in strengths.chunks(8) {
        let _ = writeln!(s, "par {}", chunk.join(", "));
    }
    for (i, eq) in equations.iter().enumerate() {
        let mut line = format!("v{i}'={}+drv{i}", eq.dv);
        for (k, e) in net.edges.iter().enumerate().filter(|(_, e)| e.to == i) {
            match e.rectification {
                Rectification::Rectified => {
                    let _ = write!(line, "+d{k}*max(v{}-v{i},0)", e.from);
                }
                Rectification::Plain => {
                    let _ = write!(line, "+d{k}*(v{}-v{i})", e.from);
                }
            }
        }
        let _ = writeln!(s, "{line}");
        let _ = writeln!(s, "w{i}'={}", eq.dw);
    }
    for (i, (v, w)) in initial.iter().enumerate() {
        let _ = writeln!(s, "init v{i}={}, w{i}={}", f(*v), f(*w));
    }
    let rows = (opts.total / opts.dt).round() as usize + 1;
    let _ = writeln!(
        s,
        "@ t0={}, total={}, dt={}, meth={}, tol={}, atol={}",
        f(opts.t0),
        f(opts.total),
        f(opts.dt),
        opts.method,
        f(opts.tol),
        f(opts.atol)
    );
    let _ = writeln!(
        s,
        "@ maxstor={}, bounds=1e6, xp=t, yp=v0, xlo={}, xhi={}, ylo=-2.5, yhi=2.5",
        rows + 10,
        f(opts.t0),
        f(opts.t0 + opts.total)
    );
    let _ = writeln!(s, "done");
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The `.ode` text of the paper's network with the body neurons of model `body`.
    fn ode_of(body: &str) -> String {
        let model = Model::from_toml_str("", "t", &[format!("neurons.body.model={body}")]).unwrap();
        let net = Network::from_model(&model).unwrap();
        let opts = XppOptions::from_model(&model);
        ode_file(&net, &net.initial_states(&model), &opts, "t")
    }

    #[test]
    fn each_form_of_the_network_is_named_once() {
        let fhn = "# dv/dt = f(v) - w + drive + coupling; dw/dt = eps (v - gam w + alf)";
        let ml = "# morris_lecar: dv/dt = (iap - gl (v - vl) - gca m_inf(v) (v - vca) - gk w (v - vk))/cm + drive + coupling; dw/dt = phi (w_inf(v) - w) cosh((v - vc)/(2 vd))";
        for (body, forms) in [
            ("fhn", vec![fhn]),
            ("keener", vec![fhn]),
            ("morris_lecar", vec![fhn, ml]),
        ] {
            let text = ode_of(body);
            let header: Vec<&str> = text
                .lines()
                .filter(|l| l.starts_with("# dv/dt") || l.starts_with("# morris_lecar:"))
                .collect();
            assert_eq!(header, forms, "{body}");
            // The form's comment lines follow the first line.
            assert_eq!(text.lines().nth(1), Some(fhn), "{body}");
        }
    }
}
