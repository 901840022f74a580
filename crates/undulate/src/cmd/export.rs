//! `undulate export wcon|ode|neuroml`: hand a simulation to other tools.

use anyhow::Result;

/// Export formats.
#[derive(clap::Subcommand, Debug)]
pub enum ExportCommand {
    /// The moving worm as WCON (Worm tracker Commons Object Notation), as real trackers write.
    Wcon(super::wcon::Args),
    /// The network as an XPPAUT .ode file (for AUTO continuation).
    Ode(super::xpp::Args),
    /// The network as NeuroML2 + LEMS (DIR/NAME.net.nml, DIR/undulate_types.xml,
    /// DIR/LEMS_NAME.xml) for jNeuroML, NEURON and the NeuroML tool chain (docs/neuroml.md).
    Neuroml(super::neuroml::ExportArgs),
}

/// Runs an export subcommand.
pub fn run(cmd: ExportCommand) -> Result<()> {
    match cmd {
        ExportCommand::Wcon(a) => super::wcon::run(a),
        ExportCommand::Ode(a) => super::xpp::run(a),
        ExportCommand::Neuroml(a) => super::neuroml::export(a),
    }
}
