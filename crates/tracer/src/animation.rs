//! glTF 2.0 animations: keyframe channels read from the file and sampled at a time.
//!
//! Sampling follows the glTF 2.0 specification (§3.11 and Appendix C): `STEP` holds a key's value
//! until the next key, `LINEAR` interpolates translations and scales linearly and rotations by
//! spherical linear interpolation along the shorter arc, `CUBICSPLINE` is the cubic Hermite spline
//! whose in/out tangents are scaled by the keyframe interval (rotations are normalised after
//! interpolation). Before the first key a channel holds its first value, after the last its last
//! value (no looping). Morph target weights are read past but not applied.

use crate::error::{Result, TracerError};
use glam::{Quat, Vec3, Vec4};
use std::path::Path;

/// How a channel interpolates between its keys.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Interpolation {
    /// The value of the last key at or before the time.
    Step,
    /// Linear (slerp for rotations).
    Linear,
    /// Cubic Hermite spline with in/out tangents per key.
    CubicSpline,
}

/// The node property a channel drives.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Property {
    /// `translation` (xyz).
    Translation,
    /// `rotation`: a unit quaternion (x, y, z, w).
    Rotation,
    /// `scale` (xyz).
    Scale,
}

/// One animated property of one node: its keyframe times and values.
#[derive(Clone, Debug)]
pub struct Channel {
    /// Index of the glTF node it animates.
    pub node: u32,
    /// Which property.
    pub property: Property,
    /// Interpolation between keys.
    pub interpolation: Interpolation,
    /// Keyframe times in seconds, strictly increasing (at least one).
    pub times: Vec<f32>,
    /// Values: one per key, or for [`Interpolation::CubicSpline`] three per key (in-tangent,
    /// value, out-tangent). Translations and scales use xyz (w = 0), rotations xyzw.
    pub values: Vec<Vec4>,
}

impl Channel {
    /// The value at `time` seconds (rotations are returned normalised).
    pub fn sample(&self, time: f32) -> Vec4 {
        let n = self.times.len();
        let cubic = self.interpolation == Interpolation::CubicSpline;
        let value = |k: usize| {
            if cubic {
                self.values[3 * k + 1]
            } else {
                self.values[k]
            }
        };
        let finish = |v: Vec4| match self.property {
            Property::Rotation => v.normalize_or(Vec4::W),
            _ => v,
        };
        // Clamp outside the key range; NaN times fall to the first key.
        if n == 1 || time.is_nan() || time <= self.times[0] {
            return finish(value(0));
        }
        if time >= self.times[n - 1] {
            return finish(value(n - 1));
        }
        // The interval [times[k], times[k + 1]) holding `time`.
        let k = self.times.partition_point(|&t| t <= time) - 1;
        let (t0, t1) = (self.times[k], self.times[k + 1]);
        let dt = t1 - t0;
        let s = ((time - t0) / dt).clamp(0.0, 1.0);
        match self.interpolation {
            Interpolation::Step => finish(value(k)),
            Interpolation::Linear => match self.property {
                Property::Rotation => Vec4::from(slerp(
                    Quat::from_vec4(value(k)),
                    Quat::from_vec4(value(k + 1)),
                    s,
                )),
                _ => value(k).lerp(value(k + 1), s),
            },
            Interpolation::CubicSpline => {
                let (v0, b0) = (self.values[3 * k + 1], self.values[3 * k + 2]);
                let (a1, v1) = (self.values[3 * (k + 1)], self.values[3 * (k + 1) + 1]);
                let (s2, s3) = (s * s, s * s * s);
                let v = v0 * (2.0 * s3 - 3.0 * s2 + 1.0)
                    + b0 * (dt * (s3 - 2.0 * s2 + s))
                    + v1 * (-2.0 * s3 + 3.0 * s2)
                    + a1 * (dt * (s3 - s2));
                finish(v)
            }
        }
    }
}

/// Spherical linear interpolation along the shorter arc (the glTF specification's Appendix C),
/// falling back to a normalised linear blend for nearly equal quaternions.
pub fn slerp(a: Quat, b: Quat, s: f32) -> Quat {
    let mut d = a.dot(b);
    let b = if d < 0.0 {
        d = -d;
        -b
    } else {
        b
    };
    if d > 0.9995 {
        return a.lerp(b, s).normalize();
    }
    let theta = d.clamp(-1.0, 1.0).acos();
    let sin = theta.sin();
    let wa = ((1.0 - s) * theta).sin() / sin;
    let wb = (s * theta).sin() / sin;
    (a * wa + b * wb).normalize()
}

/// One glTF animation.
#[derive(Clone, Debug, Default)]
pub struct Animation {
    /// Its name in the file, if any.
    pub name: Option<String>,
    /// Index in the file.
    pub index: usize,
    /// Its translation, rotation and scale channels.
    pub channels: Vec<Channel>,
}

impl Animation {
    /// First and last keyframe time over all channels (`(0, 0)` without channels).
    pub fn time_range(&self) -> (f32, f32) {
        let mut it = self
            .channels
            .iter()
            .map(|c| (c.times[0], c.times[c.times.len() - 1]));
        let Some(first) = it.next() else {
            return (0.0, 0.0);
        };
        it.fold(first, |(lo, hi), (a, b)| (lo.min(a), hi.max(b)))
    }

    /// "0 (Wheels)" for messages.
    pub fn label(&self) -> String {
        match &self.name {
            Some(n) => format!("{} ({n})", self.index),
            None => format!("{}", self.index),
        }
    }
}

/// Which animations a frame plays.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub enum AnimationSelect {
    /// Every animation of the file together.
    #[default]
    All,
    /// The animation with this index.
    Index(usize),
    /// The animation with this name.
    Name(String),
}

impl AnimationSelect {
    /// Parses `--animation`: a non-negative integer is an index, anything else a name.
    pub fn parse(s: &str) -> AnimationSelect {
        match s.parse::<usize>() {
            Ok(i) => AnimationSelect::Index(i),
            Err(_) => AnimationSelect::Name(s.to_string()),
        }
    }

    /// [`Self::parse`] of an optional `--animation` (absent: [`AnimationSelect::All`]).
    pub fn parse_opt(s: Option<&str>) -> AnimationSelect {
        s.map(AnimationSelect::parse).unwrap_or_default()
    }

    /// The animations chosen from `all`, or an error listing what the file has.
    pub fn resolve<'a>(&self, all: &'a [Animation], source: &Path) -> Result<Vec<&'a Animation>> {
        let list = || {
            if all.is_empty() {
                "the file has no animations".to_string()
            } else {
                let names: Vec<String> = all.iter().map(Animation::label).collect();
                format!("animations in the file: {}", names.join(", "))
            }
        };
        let found = match self {
            AnimationSelect::All => return Ok(all.iter().collect()),
            AnimationSelect::Index(i) => all.get(*i),
            AnimationSelect::Name(n) => all.iter().find(|a| a.name.as_deref() == Some(n)),
        };
        let what = match self {
            AnimationSelect::Index(i) => i.to_string(),
            AnimationSelect::Name(n) => n.clone(),
            AnimationSelect::All => unreachable!(),
        };
        found.map(|a| vec![a]).ok_or_else(|| {
            TracerError::Settings(format!(
                "{}: --animation {what}: no such animation; {}",
                source.display(),
                list()
            ))
        })
    }
}

/// Reads every animation of `doc`. Morph target weight channels are skipped with a warning in
/// `warnings`; malformed data (times not increasing, counts that do not match, non-finite values,
/// accessors of the wrong type) is an error naming the animation, channel and accessor.
pub fn read_animations(
    doc: &gltf::Document,
    buffers: &[gltf::buffer::Data],
    path: &Path,
    warnings: &mut Vec<String>,
) -> Result<Vec<Animation>> {
    use gltf::accessor::{DataType, Dimensions};
    use gltf::animation::util::ReadOutputs;
    let buffer_len = |b: gltf::Buffer| buffers.get(b.index()).map_or(0, |d| d.0.len());
    let mut out = Vec::new();
    let mut weights_skipped = 0usize;
    for anim in doc.animations() {
        let label = match anim.name() {
            Some(n) => format!("animation {} ({n})", anim.index()),
            None => format!("animation {}", anim.index()),
        };
        let fail = |c: usize, message: String| TracerError::Scene {
            path: path.to_path_buf(),
            message: format!("{label} channel {c}: {message}; the file is corrupt: re-export it"),
        };
        let mut channels = Vec::new();
        for (c, channel) in anim.channels().enumerate() {
            let target = channel.target();
            let node = target.node();
            let property = match target.property() {
                gltf::animation::Property::Translation => Property::Translation,
                gltf::animation::Property::Rotation => Property::Rotation,
                gltf::animation::Property::Scale => Property::Scale,
                gltf::animation::Property::MorphTargetWeights => {
                    weights_skipped += 1;
                    continue;
                }
            };
            let sampler = channel.sampler();
            let (input, output) = (sampler.input(), sampler.output());
            for acc in [&input, &output] {
                if let Some(e) = crate::loader::workarounds::accessor_layout_error(acc, &buffer_len)
                {
                    return Err(fail(c, e));
                }
            }
            if input.dimensions() != Dimensions::Scalar || input.data_type() != DataType::F32 {
                return Err(fail(
                    c,
                    format!(
                        "input accessor {} is {:?} {:?}, but keyframe times must be SCALAR FLOAT",
                        input.index(),
                        input.dimensions(),
                        input.data_type()
                    ),
                ));
            }
            let (dims_ok, want) = match property {
                Property::Rotation => (
                    output.dimensions() == Dimensions::Vec4
                        && (output.data_type() == DataType::F32 || output.normalized()),
                    "VEC4 FLOAT or normalized integers",
                ),
                _ => (
                    output.dimensions() == Dimensions::Vec3 && output.data_type() == DataType::F32,
                    "VEC3 FLOAT",
                ),
            };
            if !dims_ok {
                return Err(fail(
                    c,
                    format!(
                        "output accessor {} is {:?} {:?}, but {property:?} needs {want}",
                        output.index(),
                        output.dimensions(),
                        output.data_type()
                    ),
                ));
            }
            let reader = channel.reader(|b| buffers.get(b.index()).map(|d| &d.0[..]));
            let times: Vec<f32> = match reader.read_inputs() {
                Some(i) => i.collect(),
                None => return Err(fail(c, "its keyframe times cannot be read".into())),
            };
            let values: Vec<Vec4> = match reader.read_outputs() {
                Some(ReadOutputs::Translations(v)) | Some(ReadOutputs::Scales(v)) => {
                    v.map(|x| Vec3::from_array(x).extend(0.0)).collect()
                }
                Some(ReadOutputs::Rotations(r)) => r.into_f32().map(Vec4::from_array).collect(),
                _ => return Err(fail(c, "its keyframe values cannot be read".into())),
            };
            if let Some(k) = times.iter().position(|t| !t.is_finite()) {
                return Err(fail(
                    c,
                    format!(
                        "keyframe time {k} (accessor {}) is not finite",
                        input.index()
                    ),
                ));
            }
            if let Some(k) = times.windows(2).position(|w| w[1] <= w[0]) {
                return Err(fail(
                    c,
                    format!(
                        "keyframe times (accessor {}) must increase strictly, but key {} is at {} s after {} s",
                        input.index(),
                        k + 1,
                        times[k + 1],
                        times[k]
                    ),
                ));
            }
            let interpolation = match sampler.interpolation() {
                gltf::animation::Interpolation::Step => Interpolation::Step,
                gltf::animation::Interpolation::Linear => Interpolation::Linear,
                gltf::animation::Interpolation::CubicSpline => Interpolation::CubicSpline,
            };
            let per_key = if interpolation == Interpolation::CubicSpline {
                3
            } else {
                1
            };
            if values.len() != per_key * times.len() {
                return Err(fail(
                    c,
                    format!(
                        "{} keyframe times (accessor {}) need {} {interpolation:?} values, but accessor {} has {}",
                        times.len(),
                        input.index(),
                        per_key * times.len(),
                        output.index(),
                        values.len()
                    ),
                ));
            }
            if let Some(k) = values.iter().position(|v| !v.is_finite()) {
                return Err(fail(
                    c,
                    format!(
                        "value {k} of accessor {} is not finite ({})",
                        output.index(),
                        values[k]
                    ),
                ));
            }
            channels.push(Channel {
                node: node.index() as u32,
                property,
                interpolation,
                times,
                values,
            });
        }
        out.push(Animation {
            name: anim.name().map(str::to_string),
            index: anim.index(),
            channels,
        });
    }
    if weights_skipped > 0 {
        warnings.push(format!(
            "{weights_skipped} morph target weight channels are ignored (morph targets are not \
             supported; meshes keep their base shape)"
        ));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn channel(
        property: Property,
        interpolation: Interpolation,
        times: &[f32],
        values: &[Vec4],
    ) -> Channel {
        Channel {
            node: 0,
            property,
            interpolation,
            times: times.to_vec(),
            values: values.to_vec(),
        }
    }

    #[test]
    fn step_and_linear_translation_at_between_and_outside_keys() {
        let v = [
            Vec4::new(0.0, 0.0, 0.0, 0.0),
            Vec4::new(2.0, 4.0, -2.0, 0.0),
            Vec4::new(2.0, 0.0, 0.0, 0.0),
        ];
        let t = [1.0, 2.0, 4.0];
        let step = channel(Property::Translation, Interpolation::Step, &t, &v);
        let lin = channel(Property::Translation, Interpolation::Linear, &t, &v);
        assert_eq!(step.sample(0.0), v[0]);
        assert_eq!(step.sample(1.99), v[0]);
        assert_eq!(step.sample(2.0), v[1]);
        assert_eq!(step.sample(3.9), v[1]);
        assert_eq!(step.sample(9.0), v[2]);
        assert_eq!(lin.sample(-1.0), v[0]);
        assert_eq!(lin.sample(1.5), Vec4::new(1.0, 2.0, -1.0, 0.0));
        assert_eq!(lin.sample(3.0), Vec4::new(2.0, 2.0, -1.0, 0.0));
        assert_eq!(lin.sample(4.0), v[2]);
        assert_eq!(lin.sample(f32::NAN), v[0]);
    }

    #[test]
    fn linear_rotation_is_slerp_on_the_shorter_arc() {
        let a = Quat::IDENTITY;
        // 170° about z, stored with negative w: the shorter arc from identity is the same rotation.
        let b = -Quat::from_rotation_z(170f32.to_radians());
        let ch = channel(
            Property::Rotation,
            Interpolation::Linear,
            &[0.0, 1.0],
            &[Vec4::from(a), Vec4::from(b)],
        );
        let q = Quat::from_vec4(ch.sample(0.5));
        let want = Quat::from_rotation_z(85f32.to_radians());
        assert!(q.dot(want).abs() > 1.0 - 1e-6, "{q} vs {want}");
        // A quarter of the way: 42.5°.
        let q = Quat::from_vec4(ch.sample(0.25));
        assert!(q.dot(Quat::from_rotation_z(42.5f32.to_radians())).abs() > 1.0 - 1e-6);
    }

    #[test]
    fn cubic_spline_matches_the_hermite_formula_with_scaled_tangents() {
        // Keys at t = 2 and t = 4 (interval 2): value 1 → 3, out-tangent of key 0 = 5,
        // in-tangent of key 1 = -1. At s = 0.5: p = 0.5·1 + 2·0.125·5 + 0.5·3 + 2·(−0.125)·(−1).
        let x = |v: f32| Vec4::new(v, 0.0, 0.0, 0.0);
        let vals = [x(9.0), x(1.0), x(5.0), x(-1.0), x(3.0), x(7.0)];
        let ch = channel(
            Property::Translation,
            Interpolation::CubicSpline,
            &[2.0, 4.0],
            &vals,
        );
        assert_eq!(ch.sample(2.0).x, 1.0);
        assert_eq!(ch.sample(4.0).x, 3.0);
        assert_eq!(ch.sample(1.0).x, 1.0);
        assert_eq!(ch.sample(5.0).x, 3.0);
        let (v0, b0, v1, a1, dt) = (1.0f32, 5.0f32, 3.0f32, -1.0f32, 2.0f32);
        let want = 0.5 * v0 + dt * 0.125 * b0 + 0.5 * v1 + dt * -0.125 * a1;
        assert!(
            (ch.sample(3.0).x - want).abs() < 1e-6,
            "{}",
            ch.sample(3.0).x
        );
        // At s = 0.25: h00 = 0.84375, h10 = 0.140625, h01 = 0.15625, h11 = −0.046875.
        let want = 0.84375 * v0 + dt * 0.140625 * b0 + 0.15625 * v1 + dt * -0.046875 * a1;
        assert!((ch.sample(2.5).x - want).abs() < 1e-6);
    }

    #[test]
    fn cubic_rotation_is_normalised() {
        let q0 = Vec4::from(Quat::IDENTITY);
        let q1 = Vec4::from(Quat::from_rotation_y(1.0));
        let z = Vec4::ZERO;
        let ch = channel(
            Property::Rotation,
            Interpolation::CubicSpline,
            &[0.0, 1.0],
            &[z, q0, z, z, q1, z],
        );
        let v = ch.sample(0.3);
        assert!((v.length() - 1.0).abs() < 1e-6);
    }

    #[test]
    fn selection_by_index_and_name_and_its_errors() {
        let all = vec![
            Animation {
                name: Some("Walk".into()),
                index: 0,
                channels: vec![],
            },
            Animation {
                name: None,
                index: 1,
                channels: vec![],
            },
        ];
        let p = Path::new("s.gltf");
        assert_eq!(AnimationSelect::All.resolve(&all, p).unwrap().len(), 2);
        assert_eq!(
            AnimationSelect::parse("1").resolve(&all, p).unwrap()[0].index,
            1
        );
        assert_eq!(
            AnimationSelect::parse("Walk").resolve(&all, p).unwrap()[0].index,
            0
        );
        let msg = AnimationSelect::parse("Run")
            .resolve(&all, p)
            .unwrap_err()
            .to_string();
        assert!(
            msg.contains("Run") && msg.contains("0 (Walk)") && msg.contains("s.gltf"),
            "{msg}"
        );
        assert!(AnimationSelect::parse("2").resolve(&all, p).is_err());
    }
}
