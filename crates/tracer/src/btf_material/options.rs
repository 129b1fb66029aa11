//! How a BTF material is shown, filtered and evaluated at bounces: the options of [`super::BtfMaterial`].

/// How a BTF material is shown (paper §3.4 "disable data loading for preview", and `--smooth`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BtfMode {
    /// The measured BTF: 9 interpolated slices per evaluation.
    Full,
    /// No slice loading while rendering: a Lambertian of the dataset's mean colour.
    Preview,
    /// The smooth texture (slice nearest to frontal light and view) as a Lambertian albedo map,
    /// laid out by the same tile set, for BTF-versus-smooth comparisons (paper §4).
    Smooth,
}

/// How an evaluation combines the (up to 9) weighted slices of its light and view directions.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum BtfFilter {
    /// The weighted sum of every slice (the paper's interpolation, deterministic).
    #[default]
    Exact,
    /// One slice per evaluation, drawn with probability equal to its weight: the same value in
    /// expectation (so the same image, converged), a ninth of the slice reads per evaluation, and
    /// some noise that more samples per pixel remove. Stochastic texture filtering (Pharr et al.
    /// 2024) applied to the direction interpolation.
    Stochastic,
}

/// What a BTF vertex reached by a bounce (not by a camera ray) evaluates.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum BtfIndirect {
    /// The measured BTF, as at camera hits.
    #[default]
    Full,
    /// The spatial mean of each slice (from the dataset's mean reflectance table; no slice is
    /// read): the BTF filtered over the whole sample, as a texture is filtered over a ray's
    /// footprint, which after a bounce is wide. Directional behaviour is kept, texel detail in
    /// indirect light is not; renders with small budgets no longer decode slices for bounces.
    Mean,
}
