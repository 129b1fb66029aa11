//! The evaluation kernels of [`Factors`] and their choice at run time.
//!
//! The build targets baseline x86-64 (SSE2), so that the binary runs on any x86-64 CPU; the
//! hot loop is worth AVX2 + FMA where the CPU has them. [`Kernels::select`] asks the CPU once
//! per dataset (`is_x86_feature_detected!`) and picks, for the common padded sizes (K ≤ 32), a
//! kernel specialised to that size and to which side is shared, so that the blended rows stay
//! in registers; anything else gets the portable loops compiled with AVX2 enabled, and a CPU
//! without AVX2 the portable loops as they are. A side held as IEEE halves
//! ([`Factors::pack_half`]) exists only where the CPU also has F16C and K ≤ 32, and gets the
//! specialised kernels that widen its rows on load.

#[cfg(target_arch = "x86_64")]
mod avx2;
pub(crate) mod portable;

use super::{Factors, Side};
use crate::directions::Weights3;
use glam::Vec3;

/// Blended linear channels of the pairs and taps, and the sum of the (cosine-weighted) pair
/// weights.
pub(crate) type LinearFn =
    fn(&Factors, &[(u32, u32, f32)], &[(u32, u32); 4], &[f32; 4]) -> ([f32; 3], f32);
/// [`LinearFn`] for the pairs [`crate::directions::combine`] makes of light and view weights,
/// without making them: the same value to the bit.
pub(crate) type LinearWeightsFn =
    fn(&Factors, &Weights3, &Weights3, &[(u32, u32); 4], &[f32; 4]) -> ([f32; 3], f32);
/// Σ_pairs Σ_taps w · b · decode(pair, tap) for logarithmic models.
pub(crate) type DecodedFn = fn(&Factors, &[(u32, u32, f32)], &[(u32, u32); 4], &[f32; 4]) -> Vec3;

/// The kernels one dataset evaluates with.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Kernels {
    /// For linear colour models.
    pub linear: LinearFn,
    /// For linear colour models, from light and view weights.
    pub linear_weights: LinearWeightsFn,
    /// For logarithmic colour models.
    pub decoded: DecodedFn,
    /// What was chosen, e.g. `"avx2+fma"`.
    pub name: &'static str,
}

impl Kernels {
    /// The portable loops (any CPU).
    pub const PORTABLE: Kernels = Kernels {
        linear: portable::linear,
        linear_weights: portable::linear_weights,
        decoded: portable::decoded,
        name: "portable",
    };

    /// The fastest kernels this CPU runs for `kp` padded components with these sides (shared
    /// by all channels or not, f32 or halves).
    pub fn select(kp: usize, angular: &Side, spatial: &Side) -> Kernels {
        let half = [angular.is_half(), spatial.is_half()];
        // Half sides are made only where the kernels can read them.
        assert!(
            half == [false; 2] || Kernels::half_supported(kp),
            "factored BTF: half rows without a kernel for them (K = {kp})"
        );
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
        {
            return avx2::select(kp, angular.shared, spatial.shared, half);
        }
        Kernels::PORTABLE
    }

    /// Whether a kernel reading half-precision rows exists for `kp` padded components on this
    /// CPU: AVX2, FMA and F16C, and a specialised size (K ≤ 32).
    pub fn half_supported(kp: usize) -> bool {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2")
            && std::arch::is_x86_feature_detected!("fma")
            && std::arch::is_x86_feature_detected!("f16c")
        {
            return avx2::specialised(kp);
        }
        let _ = kp;
        false
    }
}
