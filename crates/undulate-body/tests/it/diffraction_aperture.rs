//! Fraunhofer diffraction of known apertures against theory.

use undulate_body::diffraction::{Aperture, Diffractometer};
use undulate_body::posture::Body;
use undulate_core::model::BodyConfig;

#[test]
fn rectangle_zeros_where_sinc_squared_puts_them() {
    // A w x h rectangle (pixels) on an N grid: I(kx, ky) ∝ sinc^2(kx w / N) sinc^2(ky h / N), so
    // dark fringes at kx = m N / w and ky = m N / h (m = 1, 2, ...).
    let (n, w, h) = (128usize, 16usize, 8usize);
    let p = Diffractometer::new(n).pattern(&Aperture::rectangle(n, w, h));
    assert!((p.centre() - ((w * h) as f64).powi(2)).abs() < 1e-6);
    for m in 1..(w as i64) {
        let kx = m * (n / w) as i64;
        assert!(
            p.relative(kx, 0) < 1e-24,
            "kx = {kx}: {}",
            p.relative(kx, 0)
        );
        assert!(p.relative(kx, 3) < 1e-24);
        // half-way between zeros it is bright (the side lobes)
        assert!(p.relative(kx - 4, 0) > 1e-4, "between zeros at {}", kx - 4);
    }
    for m in 1..(h as i64) {
        let ky = m * (n / h) as i64;
        assert!(
            p.relative(0, ky) < 1e-24 && p.relative(5, ky) < 1e-24,
            "ky = {ky}"
        );
    }
    // Not zero off the fringes.
    assert!(p.relative(4, 0) > 0.1 && p.relative(0, 8) > 0.1);
    // First side lobe (kx = 1.5 N / w = 12): continuous theory sinc^2(1.5) = (2 / (3 pi))^2 = 0.0450;
    // the sampled aperture gives (1 / (w sin(pi kx / N)))^2 = 0.0465, within 4 %.
    let theory = (2.0 / (3.0 * std::f64::consts::PI)).powi(2);
    let lobe = p.relative(12, 0);
    assert!(
        (lobe / theory - 1.0).abs() < 0.04,
        "side lobe {lobe} vs {theory}"
    );
    // Symmetric pattern of a real aperture.
    assert!((p.at(7, 3) - p.at(-7, -3)).abs() < 1e-9 * p.centre());
}

#[test]
fn straight_worm_diffracts_across_its_axis() {
    // A straight body along x: a thin bar, so the pattern spreads along ky (narrow direction) far
    // more than along kx.
    let body = Body::new(&BodyConfig::default(), 12).unwrap();
    let sk = body.posture(&[0.0; 12]).unwrap().skeleton();
    // A fine grid (27 pixels across the body) so the pixel quantisation of the edge is small.
    let fine = Aperture::worm(&sk, 0.08, 512, 1.5);
    assert!(fine.clear_of_edges());
    // area close to the profile's integral: width * length * integral of sqrt(1 - (2u-1)^4)
    let px = (1.5 / 512.0f64).powi(2);
    let integral = 0.874019; // ∫_0^1 sqrt(1 - (2u-1)^4) du
    let area = fine.area() * px;
    assert!((area / (0.08 * integral) - 1.0).abs() < 0.05, "area {area}");
    let a = Aperture::worm(&sk, 0.08, 128, 1.5);
    assert!(a.clear_of_edges());
    let p = Diffractometer::new(128).pattern(&a);
    assert!(p.relative(0, 6) > 10.0 * p.relative(6, 0));
}
