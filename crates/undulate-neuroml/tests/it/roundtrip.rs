//! Export, import and simulate gives the original trajectory bit for bit; what NeuroML cannot
//! hold is refused with its key; foreign NeuroML content is refused naming the element.

use undulate_core::model::Model;
use undulate_neuroml::{ExportOptions, NeuromlError, export, import_path, import_str};

const CUSTOM: &str = r#"
[network]
topology = "custom"

[[network.neurons]]
name = "A"
class = "osc"
drive = 0.05

[[network.neurons]]
name = "B"

[[network.neurons]]
name = "C"
class = "pl"
pair = 3
side = "dorsal"

[[network.edges]]
from = "A"
to = "B"
D = 0.08

[[network.edges]]
from = "B"
to = "C"
D = 0.03
rectified = false

[[network.edges]]
from = "C"
to = "A"
D = -0.15

[neurons.osc]
alpha = 0.40

[neurons.pl]
model = "keener"
epsilon = 0.1

[coupling]
drive = 0.01

[initial]
A = [1.0, 0.0]

[simulation]
t_end = 600.0
samples = 6001
"#;

fn models() -> Vec<(&'static str, Model)> {
    let none: &[&str] = &[];
    vec![
        ("paper", Model::paper()),
        (
            "custom",
            Model::from_toml_str(CUSTOM, "custom.toml", none).unwrap(),
        ),
        (
            "keener",
            Model::from_toml_str(
                "",
                "keener.toml",
                &["neurons.head.model=keener", "neurons.body.model=keener"],
            )
            .unwrap(),
        ),
        (
            "plain_driven",
            Model::from_toml_str(
                "",
                "plain.toml",
                &[
                    "coupling.rectified=false",
                    "coupling.drive=0.02",
                    "coupling.body_inhibition=-0.01",
                    "network.pairs=5",
                    "solver.method=dopri5",
                    "solver.rtol=1e-8",
                    "simulation.t_end=500",
                    "simulation.samples=2001",
                ],
            )
            .unwrap(),
        ),
    ]
}

fn roundtrip(name: &str, model: &Model) -> Model {
    let dir = tempfile::tempdir().unwrap();
    let files = export(model, &ExportOptions::named(name)).unwrap();
    let written = files.write(dir.path()).unwrap();
    assert_eq!(written.len(), 3);
    import_path(&dir.path().join(format!("{name}.net.nml"))).unwrap()
}

#[test]
fn export_import_simulate_is_bit_for_bit() {
    for (name, model) in models() {
        let back = roundtrip(name, &model);
        assert_eq!(back.simulation, model.simulation, "{name}");
        assert_eq!(back.solver, model.solver, "{name}");
        let a = undulate_core::simulate(&model).unwrap();
        let b = undulate_core::simulate(&back).unwrap();
        assert_eq!(a.trajectory.names, b.trajectory.names, "{name}");
        assert_eq!(a.network.compile(), b.network.compile(), "{name}");
        let n = a.trajectory.names.len();
        for k in 0..n {
            for (x, y) in [
                (a.trajectory.v(k), b.trajectory.v(k)),
                (a.trajectory.w(k), b.trajectory.w(k)),
            ] {
                assert!(
                    x.iter().zip(y).all(|(p, q)| p.to_bits() == q.to_bits()),
                    "{name}: neuron {k} differs"
                );
            }
        }
        // The body side of each neuron survives too (muscles read it).
        for (p, q) in a.network.neurons.iter().zip(&b.network.neurons) {
            assert_eq!((p.pair, p.side), (q.pair, q.side), "{name}: {}", p.name);
        }
        // The imported model is a model file: printed and read again, the same model.
        let none: &[&str] = &[];
        let again = Model::from_toml_str(&back.to_commented_toml(), "again.toml", none).unwrap();
        assert_eq!(again, back, "{name}");
    }
}

fn refusal(model: &Model) -> String {
    export(model, &ExportOptions::named("x"))
        .unwrap_err()
        .to_string()
}

#[test]
fn what_neuroml_cannot_hold_is_refused_with_its_key() {
    let none: &[&str] = &[];
    let elastic = Model::from_toml_str("", "m.toml", &["body.mechanics=elastic"]).unwrap();
    assert_eq!(
        refusal(&elastic),
        "body.mechanics = \"elastic\": cannot be exported to NeuroML: the elastic body is \
         integrated together with the neurons (one closed loop) and NeuroML holds the network \
         only; set body.mechanics = \"kinematic\""
    );
    let ml = Model::from_toml_str("", "m.toml", &["neurons.body.model=morris_lecar"]).unwrap();
    assert_eq!(
        refusal(&ml),
        "neurons.body.model = \"morris_lecar\": cannot be exported to NeuroML: the NeuroML \
         export writes the FitzHugh-Nagumo-form neurons (\"fhn\", \"keener\") only"
    );
    let m = Model::from_toml_str("", "m.toml", none).unwrap();
    let e = export(&m, &ExportOptions::named("2bad-name")).unwrap_err();
    assert!(
        e.to_string()
            .starts_with("--name \"2bad-name\": must be an identifier"),
        "{e}"
    );
    let mut o = ExportOptions::named("x");
    o.step = Some(5000.0);
    let e = export(&m, &o).unwrap_err();
    assert_eq!(
        e.to_string(),
        "--step 5000: must be positive and at most the run's length 2000"
    );
}

const CORE_FN: &str = r#"<?xml version="1.0" encoding="UTF-8"?>
<neuroml xmlns="http://www.neuroml.org/schema/neuroml2" id="fn">
    <fitzHughNagumo1969Cell id="fn1" a="0.7" b="0.8" I="0.5" phi="0.08" V0="-1.2" W0="-0.6"/>
    <network id="net">
        <population id="pop" component="fn1" size="3"/>
        <population id="solo" component="fn1" size="1"/>
    </network>
</neuroml>
"#;

#[test]
fn uncoupled_core_fitzhugh_nagumo_cells_are_read() {
    let m = import_str(CORE_FN, "fn.net.nml", None).unwrap();
    let names: Vec<&str> = m.network.neurons.iter().map(|n| n.name.as_str()).collect();
    assert_eq!(names, ["pop_0", "pop_1", "pop_2", "solo"]);
    let p = m.neurons["cell"];
    assert_eq!((p.epsilon, p.gamma, p.alpha), (0.08, 0.8, 0.7));
    assert!(m.network.neurons.iter().all(|n| n.drive == 0.5));
    assert_eq!(m.initial["pop_1"], [-1.2, -0.6]);
    assert!(m.network.edges.is_empty());
    // An isolated cell's trajectory is the core type's equations: dV/dt at the start.
    let run = undulate_core::simulate(&m).unwrap();
    let v = run.trajectory.v(0);
    let dt = m.simulation.dt();
    let slope = (v[1] - v[0]) / dt;
    let expected = -1.2 - (-1.2f64).powi(3) / 3.0 + 0.6 + 0.5;
    assert!((slope - expected).abs() < 0.01, "{slope} vs {expected}");
}

fn import_error(text: &str) -> String {
    match import_str(text, "in.net.nml", None) {
        Err(e @ NeuromlError::Unmappable { .. }) => e.to_string(),
        other => panic!("expected an unmappable element, got {other:?}"),
    }
}

#[test]
fn foreign_neuroml_is_refused_naming_the_element() {
    let izh = CORE_FN.replace(
        "<fitzHughNagumo1969Cell id=\"fn1\"",
        "<izhikevich2007Cell id=\"izh\"/>\n    <fitzHughNagumo1969Cell id=\"fn1\"",
    );
    assert_eq!(
        import_error(&izh),
        "in.net.nml:3: <izhikevich2007Cell id=\"izh\">: no undulate model has this element \
         (undulate reads networks of its own types and uncoupled fitzHughNagumo1969Cells)"
    );
    let input = CORE_FN.replace(
        "    </network>",
        "        <inputList id=\"stim\" population=\"pop\" component=\"pg\"/>\n    </network>",
    );
    assert!(
        import_error(&input).starts_with(
            "in.net.nml:7: <inputList id=\"stim\">: no undulate model has this element"
        ),
        "{}",
        import_error(&input)
    );
    let missing = CORE_FN.replace(
        "component=\"fn1\" size=\"3\"",
        "component=\"hh\" size=\"3\"",
    );
    assert!(
        import_error(&missing)
            .starts_with("in.net.nml:5: <population id=\"pop\">: component=\"hh\""),
        "{}",
        import_error(&missing)
    );
    // A coupling onto a core cell, whose equations have no synaptic current.
    let coupled = CORE_FN.replace(
        "    </network>",
        "        <continuousProjection id=\"p\" presynapticPopulation=\"solo\" postsynapticPopulation=\"pop\">\n\
         <continuousConnection id=\"0\" preCell=\"0\" postCell=\"1\" preComponent=\"s\" postComponent=\"g\"/>\n\
         </continuousProjection>\n    </network>",
    );
    let e = import_error(&coupled);
    assert!(e.contains("preComponent=\"s\""), "{e}");
    match import_str("<neuroml><network id=\"n\"></neuroml>", "bad.nml", None) {
        Err(NeuromlError::Xml { path, .. }) => assert_eq!(path, "bad.nml"),
        other => panic!("{other:?}"),
    }
}
