//! The closed loop's Lyapunov exponent (`undulate_analysis::closed_loop`): the variational
//! equations by finite-difference tangents and the two-trajectory method with renormalisation
//! agree with each other on a small closed loop, and with the exact variational equations on the
//! Lorenz system (largest exponent 0.9056).

use undulate_analysis::closed_loop::{FiniteTangent, Separation, model_spectrum};
use undulate_analysis::lyapunov::{BenettinOptions, Lorenz, Variational, benettin};
use undulate_body::mechanics::ClosedLoop;
use undulate_core::model::{Mechanics, Model};
use undulate_core::network::Network;
use undulate_core::solver::{NativeIntegrator, OdeRhs};

/// Lorenz as a plain right-hand side, without its Jacobian.
struct LorenzRhs(Lorenz);

impl OdeRhs for LorenzRhs {
    fn dim(&self) -> usize {
        3
    }
    fn rhs(&self, t: f64, y: &[f64], dy: &mut [f64]) {
        Variational::rhs(&self.0, t, y, dy)
    }
}

fn lorenz_opts() -> BenettinOptions {
    BenettinOptions {
        exponents: 1,
        interval: 0.5,
        transient: 20.0,
        time: 400.0,
        ..BenettinOptions::default()
    }
}

#[test]
fn both_methods_find_the_lorenz_exponent() {
    let x0 = [1.0, 1.0, 20.0];
    let opts = lorenz_opts();
    let exact = benettin(&Lorenz::default(), &x0, &opts, &NativeIntegrator).unwrap();
    let tangent = benettin(
        &FiniteTangent::new(LorenzRhs(Lorenz::default())),
        &x0,
        &opts,
        &NativeIntegrator,
    )
    .unwrap();
    let two = benettin(
        &Separation::new(LorenzRhs(Lorenz::default()), 1e-8),
        &x0,
        &opts,
        &NativeIntegrator,
    )
    .unwrap();
    let (e, t, s) = (exact.exponents[0], tangent.exponents[0], two.exponents[0]);
    println!("Lorenz: exact tangents {e:.5}, finite-difference {t:.5}, two trajectories {s:.5}");
    assert!((e - 0.9056).abs() < 0.05, "{e}");
    assert!(
        (t - e).abs() < 0.01 * e,
        "finite-difference tangents {t} against {e}"
    );
    assert!((s - e).abs() < 0.03 * e, "two trajectories {s} against {e}");
}

/// A small closed loop: four pairs on agar, the whole loop (neurons, muscles and rod) in one
/// state; both estimators from the same state after a transient.
#[test]
fn the_two_methods_agree_on_a_small_closed_loop() {
    let mut model = Model::paper();
    model.network.pairs = 4;
    model.body.mechanics = Mechanics::Elastic;
    model.environment.medium = 1.0;
    model.coupling.gap = 0.07;
    let network = Network::from_model(&model).unwrap();
    let opts = BenettinOptions {
        exponents: 1,
        interval: 1.0,
        transient: 100.0,
        time: 400.0,
        ..BenettinOptions::default()
    };
    let states = network.initial_states(&model);
    let sys = ClosedLoop::new(&model, &network).unwrap();
    let y0 = sys.initial_state(&states);
    let (tangent, method) = model_spectrum(
        &model,
        &network,
        &y0,
        &opts,
        &undulate_core::progress::Silent,
    )
    .unwrap();
    assert_eq!(method, "benettin (closed loop, finite-difference tangents)");
    let two = benettin(
        &Separation::new(sys, 1e-7),
        &y0,
        &opts,
        undulate_core::integrator_of(&model),
    )
    .unwrap();
    let (a, b) = (tangent.exponents[0], two.exponents[0]);
    let se = tangent.std_error[0].max(two.std_error[0]);
    println!(
        "closed loop, 4 pairs on agar: finite-difference tangents {a:.6} +- {:.6}, two trajectories {b:.6} +- {:.6}",
        tangent.std_error[0], two.std_error[0]
    );
    // A limit cycle: the largest exponent is the neutral direction along the orbit, 0.
    assert!(
        (a - b).abs() <= 3.0 * se + 0.002,
        "the methods disagree: {a} and {b} (standard error {se})"
    );
    assert!(a.abs() < 0.01 && b.abs() < 0.01, "{a}, {b}");
}
