//! The glTF BRDF's importance sampling (GGX visible normals + cosine lobe) against its pdf and its
//! evaluation: a chi-square goodness-of-fit test of sampled directions against the pdf integrated
//! over (θ, φ) bins, and an integral test (E[f·cos/pdf] over samples = ∫ f·cos dω by quadrature).

use glam::{Vec2, Vec3};
use tracer::bsdf::{Bxdf, GltfBrdf};
use tracer::sampler::Sampler;

const NT: usize = 16;
const NP: usize = 32;

fn dir(theta: f64, phi: f64) -> Vec3 {
    Vec3::new(
        (theta.sin() * phi.cos()) as f32,
        (theta.sin() * phi.sin()) as f32,
        theta.cos() as f32,
    )
}

/// Bin of a direction in (cos θ, φ), uniform in cos θ so each bin has equal solid angle.
fn bin(w: Vec3) -> usize {
    let t = (((1.0 - w.z.clamp(0.0, 1.0)) as f64) * NT as f64) as usize;
    let phi = (w.y as f64)
        .atan2(w.x as f64)
        .rem_euclid(2.0 * std::f64::consts::PI);
    let p = (phi / (2.0 * std::f64::consts::PI) * NP as f64) as usize;
    t.min(NT - 1) * NP + p.min(NP - 1)
}

/// Expected probability of each bin: the pdf integrated by a 24×24 midpoint rule per bin (fine
/// enough for the narrow lobe of roughness 0.25 at normal incidence).
fn expected(b: &GltfBrdf, wo: Vec3) -> Vec<f64> {
    let k = 24;
    let d_omega = (1.0 / NT as f64) * (2.0 * std::f64::consts::PI / NP as f64) / (k * k) as f64;
    let mut e = vec![0.0; NT * NP];
    for t in 0..NT {
        for p in 0..NP {
            let mut s = 0.0;
            for i in 0..k {
                for j in 0..k {
                    let c = 1.0 - (t as f64 + (i as f64 + 0.5) / k as f64) / NT as f64;
                    let phi = (p as f64 + (j as f64 + 0.5) / k as f64) / NP as f64
                        * 2.0
                        * std::f64::consts::PI;
                    s += b.pdf(wo, dir(c.acos(), phi)) as f64;
                }
            }
            e[t * NP + p] = s * d_omega;
        }
    }
    e
}

/// Upper quantile of χ²(k) at significance ~1e-4 (Wilson–Hilferty, z = 3.72).
fn chi2_critical(k: f64) -> f64 {
    let z = 3.72;
    k * (1.0 - 2.0 / (9.0 * k) + z * (2.0 / (9.0 * k)).sqrt()).powi(3)
}

fn check(base: Vec3, metallic: f32, roughness: f32, theta_o: f32, seed: u64) {
    let b = GltfBrdf::new(base, metallic, roughness);
    let wo = Vec3::new(theta_o.sin(), 0.0, theta_o.cos());
    let n = 300_000u64;
    let mut counts = vec![0u64; NT * NP];
    let mut s = Sampler::new(seed, 0, 0);
    let mut estimate = Vec3::ZERO.as_dvec3();
    for _ in 0..n {
        if let Some(smp) = b.sample(wo, s.next_2d(), s.next_f32()) {
            counts[bin(smp.wi)] += 1;
            estimate += (smp.f / smp.pdf).as_dvec3();
        }
    }
    let exp = expected(&b, wo);
    // Pool bins with expected count < 5 into one cell, as usual for the test.
    let (mut chi2, mut dof, mut pool_o, mut pool_e) = (0.0, 0usize, 0.0, 0.0);
    for (o, e) in counts.iter().zip(&exp) {
        let e = e * n as f64;
        if e < 5.0 {
            pool_o += *o as f64;
            pool_e += e;
        } else {
            chi2 += (*o as f64 - e).powi(2) / e;
            dof += 1;
        }
    }
    if pool_e >= 5.0 {
        chi2 += (pool_o - pool_e).powi(2) / pool_e;
        dof += 1;
    }
    let crit = chi2_critical((dof - 1) as f64);
    assert!(
        chi2 < crit,
        "chi² {chi2:.1} ≥ {crit:.1} (dof {dof}) for base {base}, metallic {metallic}, roughness {roughness}, θo {theta_o}"
    );

    // Integral test: quadrature of f·cos over the hemisphere, uniform in (cos θ, φ).
    let (qt, qp) = (400, 200);
    let mut q = glam::DVec3::ZERO;
    for i in 0..qt {
        let c = (i as f64 + 0.5) / qt as f64;
        for j in 0..qp {
            let phi = (j as f64 + 0.5) / qp as f64 * 2.0 * std::f64::consts::PI;
            q += b.eval(wo, dir(c.acos(), phi)).as_dvec3();
        }
    }
    q *= 2.0 * std::f64::consts::PI / (qt * qp) as f64;
    let mc = estimate / n as f64;
    let rel = ((mc - q).abs() / q.max(glam::DVec3::splat(1e-3))).max_element();
    // The Monte Carlo estimate has a standard error well under 1 % here; the quadrature of a peaky
    // lobe is good to a few 0.1 %.
    assert!(
        rel < 0.02,
        "∫f·cos: sampled {mc} vs quadrature {q} (metallic {metallic}, roughness {roughness})"
    );
}

#[test]
fn rough_dielectric() {
    check(Vec3::new(0.8, 0.3, 0.1), 0.0, 0.7, 0.5, 1);
}

#[test]
fn glossy_metal_at_an_angle() {
    check(Vec3::new(0.9, 0.7, 0.4), 1.0, 0.35, 1.0, 2);
}

#[test]
fn mixed_material_near_grazing() {
    check(Vec3::splat(0.5), 0.5, 0.5, 1.3, 3);
}

#[test]
fn smooth_metal_normal_incidence() {
    check(Vec3::ONE, 1.0, 0.25, 0.0, 4);
}

#[test]
fn sampling_weights_of_a_given_wo_are_finite() {
    let b = GltfBrdf::new(Vec3::ONE, 1.0, 0.05);
    let mut s = Sampler::new(9, 0, 0);
    for _ in 0..10_000 {
        let wo = tracer::sampling::cosine_hemisphere(s.next_2d());
        if let Some(smp) = b.sample(wo, Vec2::new(s.next_f32(), s.next_f32()), s.next_f32()) {
            assert!((smp.f / smp.pdf).is_finite() && smp.pdf > 0.0);
        }
    }
}
