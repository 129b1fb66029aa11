//! The evaluation kernels of [`Factors`] and their choice at run time.
//!
//! The build targets baseline x86-64 (SSE2), so that the binary runs on any x86-64 CPU; the
//! hot loop is worth AVX2 + FMA where the CPU has them. [`Kernels::select`] asks the CPU once
//! per dataset (`is_x86_feature_detected!`) and picks, for the common padded sizes (K ≤ 32), a
//! kernel specialised to that size and to which side is shared, so that the blended rows stay
//! in registers; anything else gets the portable loops compiled with AVX2 enabled, and a CPU
//! without AVX2 the portable loops as they are.

#[cfg(target_arch = "x86_64")]
mod avx2;
pub(crate) mod portable;

use super::Factors;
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

    /// The fastest kernels this CPU runs for `kp` padded components with the given sides
    /// shared by all channels.
    pub fn select(kp: usize, angular_shared: bool, spatial_shared: bool) -> Kernels {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
        {
            return avx2::select(kp, angular_shared, spatial_shared);
        }
        let _ = (kp, angular_shared, spatial_shared);
        Kernels::PORTABLE
    }
}
