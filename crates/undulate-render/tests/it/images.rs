//! Rendered images: sizes, non-blank content, the expected elements, and the worm inside the
//! frame for the whole default run.

use undulate_body::muscles::Muscles;
use undulate_body::posture::{Body, frame_indices, skeletons};
use undulate_core::network::Side;
use undulate_core::{Model, simulate};
use undulate_render::dashboard::{self, Dashboard};
use undulate_render::nullclines::{self, PhasePlane};
use undulate_render::video::{self, BODY, WormView};

fn count_color(rgb: &[u8], c: (u8, u8, u8), tol: i32) -> usize {
    rgb.chunks_exact(3)
        .filter(|p| {
            (p[0] as i32 - c.0 as i32).abs() <= tol
                && (p[1] as i32 - c.1 as i32).abs() <= tol
                && (p[2] as i32 - c.2 as i32).abs() <= tol
        })
        .count()
}

fn non_white_fraction(rgb: &[u8]) -> f64 {
    rgb.chunks_exact(3)
        .filter(|p| p[0] < 245 || p[1] < 245 || p[2] < 245)
        .count() as f64
        / (rgb.len() / 3) as f64
}

#[test]
fn dashboard_has_traces_kymograph_and_film() {
    let mut model = Model::paper();
    model.simulation.t_end = 300.0;
    model.simulation.samples = 3001;
    let run = simulate(&model).unwrap();
    let m = Muscles::from_trajectory(&run.trajectory, &run.network, &model.muscles).unwrap();
    let body = Body::new(&model.body, m.pairs()).unwrap();
    let idx = frame_indices(&run.trajectory.t, 200.0, 300.0, 0.0);
    let ventral: Vec<Vec<f64>> = (0..12)
        .map(|k| {
            run.trajectory
                .v(run.network.find(k, Side::Ventral).unwrap())[idx[0]..=idx[idx.len() - 1]]
                .to_vec()
        })
        .collect();
    let frames = frame_indices(&run.trajectory.t, 260.0, 300.0, 5.0);
    let film = frames
        .iter()
        .map(|&i| run.trajectory.t[i])
        .zip(skeletons(&m, &body, &frames).unwrap())
        .collect();
    let d = Dashboard {
        t: idx.iter().map(|&i| run.trajectory.t[i]).collect(),
        ventral,
        film,
        body_width: 0.08,
        title: "test".into(),
    };
    let rgb = dashboard::dashboard_rgb(&d).unwrap();
    assert_eq!(
        rgb.len(),
        (dashboard::SIZE.0 * dashboard::SIZE.1 * 3) as usize
    );
    let f = non_white_fraction(&rgb);
    assert!(f > 0.2 && f < 0.9, "non-white fraction {f}");
    assert!(
        count_color(&rgb, (BODY.0, BODY.1, BODY.2), 3) > 2000,
        "film strip bodies drawn"
    );
    // the kymograph's extremes: depolarised red and hyperpolarised blue
    assert!(count_color(&rgb, (165, 15, 21), 40) > 2000);
    assert!(count_color(&rgb, (33, 62, 140), 40) > 2000);
    let png = undulate_render::encode_png(&rgb, dashboard::SIZE.0, dashboard::SIZE.1).unwrap();
    assert_eq!(&png[1..4], b"PNG");
    let svg = dashboard::dashboard_svg(&d).unwrap();
    assert!(
        svg.contains("<svg") && svg.contains("ventral membrane potentials") && svg.contains("V11")
    );
}

#[test]
fn phase_plane_shows_both_w_nullclines_and_the_trajectory() {
    let traj: Vec<(f64, f64)> = (0..200)
        .map(|i| {
            let a = i as f64 * 0.05;
            (1.8 * a.cos(), 0.3 + 0.6 * a.sin())
        })
        .collect();
    let p = PhasePlane {
        epsilon: 0.08,
        gamma: 0.8,
        alpha_oscillatory: 0.33,
        alpha_excitable: 0.47,
        trajectory: traj,
        trajectory_label: "test".into(),
    };
    let rgb = nullclines::phase_plane_rgb(&p).unwrap();
    assert_eq!(
        rgb.len(),
        (nullclines::SIZE.0 * nullclines::SIZE.1 * 3) as usize
    );
    assert!(
        count_color(&rgb, (0, 140, 70), 10) > 800,
        "oscillatory w-nullcline (green)"
    );
    assert!(
        count_color(&rgb, (220, 110, 0), 10) > 800,
        "excitable w-nullcline (orange)"
    );
    assert!(
        count_color(&rgb, (40, 80, 200), 10) > 800,
        "trajectory (blue)"
    );
    assert!(
        count_color(&rgb, (0, 0, 0), 30) > 3000,
        "v-nullclines and text (black)"
    );
}

#[test]
fn worm_stays_inside_the_frame_for_the_whole_default_run() {
    let model = Model::paper();
    let run = simulate(&model).unwrap();
    let m = Muscles::from_trajectory(&run.trajectory, &run.network, &model.muscles).unwrap();
    let body = Body::new(&model.body, m.pairs()).unwrap();
    let t = &run.trajectory.t;
    // the `render` defaults: a frame every 2 time units over the whole run, 640 x 400
    let frames = frame_indices(t, t[0], t[t.len() - 1], 2.0);
    assert_eq!(frames.len(), 1001);
    let sk = skeletons(&m, &body, &frames).unwrap();
    let width = model.body.width * model.body.length;
    let view = WormView::fit(&sk, width, 640, 400);
    let bg = (246u8, 244u8, 238u8);
    for (k, s) in sk.iter().enumerate() {
        assert!(
            view.contains(s, width),
            "frame {k}: outline leaves the view"
        );
        let rgb = video::draw_worm_frame(&view, s, width, "t").unwrap();
        assert_eq!(rgb.len(), 640 * 400 * 3);
        // the outermost two rings of pixels are background in every frame
        let px = |x: usize, y: usize| {
            let o = (y * 640 + x) * 3;
            (rgb[o], rgb[o + 1], rgb[o + 2])
        };
        for x in 0..640 {
            for y in [0, 1, 398, 399] {
                assert_eq!(
                    px(x, y),
                    bg,
                    "frame {k}: pixel ({x}, {y}) is not background"
                );
            }
        }
        for y in 0..400 {
            for x in [0, 1, 638, 639] {
                assert_eq!(
                    px(x, y),
                    bg,
                    "frame {k}: pixel ({x}, {y}) is not background"
                );
            }
        }
        assert!(
            count_color(&rgb, (BODY.0, BODY.1, BODY.2), 0) > 300,
            "frame {k}: no body drawn"
        );
    }
}

#[test]
fn gif_has_every_frame() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("t.gif");
    let n = video::write_video(
        &path,
        32,
        16,
        10,
        3,
        None,
        &undulate_core::progress::Silent,
        |i| Ok(vec![(i * 100) as u8; 32 * 16 * 3]),
    )
    .unwrap();
    assert_eq!(n, 3);
    let bytes = std::fs::read(&path).unwrap();
    assert_eq!(&bytes[..6], b"GIF89a");
    assert_eq!(u16::from_le_bytes([bytes[6], bytes[7]]), 32);
    assert_eq!(u16::from_le_bytes([bytes[8], bytes[9]]), 16);
    // image descriptors (0x2C after a graphic control extension) = frames
    let mut opts = gif::DecodeOptions::new();
    opts.set_color_output(gif::ColorOutput::RGBA);
    let mut dec = opts.read_info(std::io::Cursor::new(bytes)).unwrap();
    let mut frames = 0;
    let mut greys = Vec::new();
    while let Some(f) = dec.read_next_frame().unwrap() {
        greys.push(f.buffer[0]);
        frames += 1;
    }
    assert_eq!(frames, 3);
    // the grey levels survive the palette within one step of the ramp
    for (i, g) in greys.iter().enumerate() {
        assert!((*g as i32 - (i * 100) as i32).abs() <= 4, "frame {i}: {g}");
    }
}
