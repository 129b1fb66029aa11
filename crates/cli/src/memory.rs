//! The memory guard: estimate what a render will hold and refuse before allocating it when the
//! machine cannot give that much, instead of being killed by the OOM killer halfway through.

/// The parts of a render that scale with its settings, in bytes.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct MemoryEstimate {
    /// Film: per pixel RGB sums (f64), a sample count, and the output image.
    pub film: u64,
    /// BTF slice caches: their budgets, which they never exceed.
    pub btf_caches: u64,
    /// Scene geometry, BVH and textures, estimated from the scene file size.
    pub scene: u64,
}

impl MemoryEstimate {
    /// The film's share for a `width × height` image.
    pub fn film_bytes(width: u32, height: u32) -> u64 {
        // 3 × f64 sums + u32 count while rendering, then 3 × f32 (EXR) or 3 × u8 (PNG) on output.
        (width as u64) * (height as u64) * (3 * 8 + 4 + 3 * 4)
    }

    /// A generous bound for the decoded scene: glTF buffers and images decode to a few times their
    /// size on disk, and the BVH adds about 200 bytes per triangle (≈ 60 bytes of file). Only the
    /// files the scene read count, not whatever else lies in its folder.
    pub fn scene_bytes(scene: &tracer::Scene) -> u64 {
        scene.input_files.iter().map(|(_, n)| n).sum::<u64>() * 8
    }

    /// Everything together.
    pub fn total(&self) -> u64 {
        self.film + self.btf_caches + self.scene
    }
}

/// Memory the kernel says it can give us now (`MemAvailable`), or `None` where that is unknown.
pub fn available_bytes() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    parse_meminfo_available(&text)
}

fn parse_meminfo_available(text: &str) -> Option<u64> {
    let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024)
}

/// Byte counts are printed the way `btf-trace info` prints them.
pub use btf::info::human_bytes;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_mem_available() {
        let text = "MemTotal:       24000000 kB\nMemFree:  100 kB\nMemAvailable:   2048 kB\n";
        assert_eq!(parse_meminfo_available(text), Some(2048 * 1024));
        assert_eq!(parse_meminfo_available("MemTotal: 1 kB\n"), None);
    }

    #[test]
    fn film_estimate_scales_with_pixels() {
        assert_eq!(MemoryEstimate::film_bytes(2, 3), 6 * 40);
        assert_eq!(MemoryEstimate::film_bytes(0, 100), 0);
    }

    #[test]
    fn human_bytes_uses_binary_units() {
        assert_eq!(human_bytes(512), "512 B");
        assert_eq!(human_bytes(3 * 1024 * 1024), "3.0 MiB");
    }
}
