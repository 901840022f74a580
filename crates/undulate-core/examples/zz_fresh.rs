use undulate_core::solver::OdeRhs;
use undulate_core::{Model, Network, system::NetworkSystem};
fn main() {
    let model = Model::paper();
    let net = Network::from_model(&model).unwrap();
    let sys = NetworkSystem::new(&net);
    let y0 = sys.pack(&net.initial_states(&model));
    let mut g = vec![0.0; sys.switching_count()];
    let mut y = y0.clone();
    for (i, v) in y.iter_mut().enumerate() {
        *v += 0.3 * ((i * 7 % 5) as f64 - 2.0);
    }
    sys.switching(&y, &mut g);
    let pos: Vec<bool> = g.iter().map(|&x| x > 0.0).collect();
    let mut coef = vec![0.0; sys.mode_len()];
    sys.mode_coefficients(&pos, &mut coef);
    let mut dy = vec![0.0; y.len()];
    let mut dy2 = vec![0.0; y.len()];
    sys.rhs(0.0, &y, &mut dy);
    sys.rhs_mode(0.0, &y, &coef, &mut dy2);
    assert_eq!(dy, dy2);
    for _ in 0..3 {
        let t = std::time::Instant::now();
        for _ in 0..1_000_000 {
            sys.rhs(0.0, std::hint::black_box(&y), &mut dy);
        }
        let a = t.elapsed().as_secs_f64() * 1e3;
        let t = std::time::Instant::now();
        for _ in 0..1_000_000 {
            sys.rhs_mode(0.0, std::hint::black_box(&y), &coef, &mut dy2);
        }
        let b = t.elapsed().as_secs_f64() * 1e3;
        println!("rhs {a:.1} ns, rhs_mode {b:.1} ns");
    }
}
