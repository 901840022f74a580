//! One module per subcommand.

pub mod analyze;
pub mod chaos;
pub mod circuit;
pub mod common;
pub mod diffraction;
pub mod dynamics;
pub mod export;
pub mod fit;
pub mod lyapunov;
pub mod model;
pub mod neuroml;
pub mod progress;
pub mod render;
pub mod serve;
pub mod simulate;
pub mod sweep;
pub mod wcon;
pub mod xpp;
