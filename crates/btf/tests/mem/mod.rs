//! An in-memory slice source for the cache tests.
#![allow(dead_code)]

use btf::{
    AzimuthConvention, BtfError, DirectionSet, Encoding, SampleKind, Slice, SliceData, SliceSource,
};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU32, Ordering};

/// An in-memory dataset whose slices are a function of (light, view); counts decodes per slice.
pub struct Mem {
    pub lights: DirectionSet,
    pub views: DirectionSet,
    pub size: u32,
    pub decodes: Vec<AtomicU32>,
    pub delay: std::time::Duration,
    pub root: PathBuf,
}

impl Mem {
    pub fn new(delay_ms: u64) -> Mem {
        let lights = DirectionSet::rings(&[(0, 1), (30, 6), (60, 12)]);
        let views = DirectionSet::rings(&[(0, 1), (45, 4)]);
        let n = lights.len() * views.len();
        Mem {
            lights,
            views,
            size: 8,
            decodes: (0..n).map(|_| AtomicU32::new(0)).collect(),
            delay: std::time::Duration::from_millis(delay_ms),
            root: PathBuf::from("mem"),
        }
    }
    pub fn expected(&self, light: u32, view: u32) -> Vec<u8> {
        (0..self.size * self.size * 3)
            .map(|i| (i * 7 + light * 31 + view * 101) as u8)
            .collect()
    }
}

impl SliceSource for Mem {
    fn lights(&self) -> &DirectionSet {
        &self.lights
    }
    fn views(&self) -> &DirectionSet {
        &self.views
    }
    fn width(&self) -> u32 {
        self.size
    }
    fn height(&self) -> u32 {
        self.size
    }
    fn encoding(&self) -> Encoding {
        Encoding::Linear
    }
    fn convention(&self) -> AzimuthConvention {
        AzimuthConvention::BONN
    }
    fn sample_kind(&self) -> SampleKind {
        SampleKind::U8
    }
    fn decode(&self, light: u32, view: u32) -> Result<Slice, BtfError> {
        self.decodes[(light as usize) * self.views.len() + view as usize]
            .fetch_add(1, Ordering::SeqCst);
        if !self.delay.is_zero() {
            std::thread::sleep(self.delay);
        }
        Slice::new(
            self.size,
            self.size,
            SliceData::U8(self.expected(light, view)),
            Encoding::Linear,
        )
    }
    fn format_name(&self) -> String {
        "memory".into()
    }
    fn root(&self) -> &Path {
        &self.root
    }
    fn size_on_disk(&self) -> u64 {
        0
    }
}

pub fn raw(s: &Slice) -> &[u8] {
    match s.data() {
        SliceData::U8(v) => v,
        _ => panic!("u8 expected"),
    }
}
