//! Instruction-set paths for the hot loops, chosen at run time.
//!
//! The right-hand side ([`crate::system::NetworkSystem`]) and the native integrator
//! ([`crate::solver::native`]) are compiled several times, for the target's baseline and with
//! AVX2 or AVX-512 enabled, and pick the fastest one the CPU has. A binary built for plain x86-64
//! therefore runs everywhere and still uses wide vectors where they exist. Rust never fuses a
//! multiply and an add unless asked (`mul_add`), and the loops keep their order, so the paths
//! produce the same bits: results do not depend on the machine.
//!
//! ```
//! use undulate_core::isa::Isa;
//! assert!(Isa::available().contains(&Isa::Baseline));
//! assert!(Isa::available().contains(&Isa::detect()));
//! ```

/// The instruction sets with code paths of their own. Every path does the same operations in the
/// same order (no fused multiply-add, no reassociation), so all give bit-identical results; they
/// differ only in speed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Isa {
    /// The target's baseline (SSE2 on x86-64).
    Baseline,
    /// 256-bit AVX2.
    Avx2,
    /// 512-bit AVX-512F.
    Avx512,
}

impl Isa {
    /// The fastest path this CPU runs.
    pub fn detect() -> Isa {
        *Isa::available().last().unwrap_or(&Isa::Baseline)
    }

    /// Every path this CPU runs, slowest first.
    pub fn available() -> Vec<Isa> {
        #[allow(unused_mut)]
        let mut v = vec![Isa::Baseline];
        #[cfg(target_arch = "x86_64")]
        {
            if std::is_x86_feature_detected!("avx2") {
                v.push(Isa::Avx2);
            }
            if std::is_x86_feature_detected!("avx512f") {
                v.push(Isa::Avx512);
            }
        }
        v
    }

    /// Its name: `baseline`, `avx2`, `avx512`.
    pub fn name(self) -> &'static str {
        match self {
            Isa::Baseline => "baseline",
            Isa::Avx2 => "avx2",
            Isa::Avx512 => "avx512",
        }
    }
}
