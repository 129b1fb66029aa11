//! Dataset readers behind one trait: folders of slices (UBO2003 layout or `btf.json`) and Bonn
//! binary `.btf` files (UBO2014).

use crate::BtfError;
use crate::convention::AzimuthConvention;
use crate::directions::DirectionSet;
use crate::slice::{Encoding, SampleKind, Slice};
use glam::Vec3;
use std::path::{Path, PathBuf};

pub use crate::manifest::{MANIFEST_NAME, Manifest, ManifestSlice};
pub use crate::ubo2003::Ubo2003Folder;

/// A measured BTF: direction sets, slice geometry, and slice decoding by (light, view) index.
///
/// Slice (l, v) is the sample under light `lights()[l]` seen from view `views()[v]`; directions are in the
/// dataset frame of [`SliceSource::convention`].
pub trait SliceSource: Send + Sync {
    /// Light directions.
    fn lights(&self) -> &DirectionSet;
    /// View directions.
    fn views(&self) -> &DirectionSet;
    /// Slice width in texels.
    fn width(&self) -> u32;
    /// Slice height in texels.
    fn height(&self) -> u32;
    /// How integer channel values map to linear radiance.
    fn encoding(&self) -> Encoding;
    /// The azimuth convention of the direction sets.
    fn convention(&self) -> AzimuthConvention;
    /// How decoded slices are stored (every slice is stored the same way).
    fn sample_kind(&self) -> SampleKind;
    /// Decodes slice (light, view).
    fn decode(&self, light: u32, view: u32) -> Result<Slice, BtfError>;
    /// A short format name, e.g. `UBO2003 folder`.
    fn format_name(&self) -> String;
    /// The dataset's root folder or file.
    fn root(&self) -> &Path;
    /// Total bytes of the dataset's files.
    fn size_on_disk(&self) -> u64;
    /// Mean linear RGB of the frontal slice when the dataset records it (no decoding).
    fn mean_color_hint(&self) -> Option<Vec3> {
        None
    }
    /// Per-slice mean linear RGB, indexed light · views + view, when the dataset records it.
    fn mean_table_hint(&self) -> Option<Vec<Vec3>> {
        None
    }
    /// The file that holds slice (light, view), for messages.
    fn slice_path(&self, light: u32, view: u32) -> Option<PathBuf> {
        let _ = (light, view);
        None
    }
    /// Bytes of one decoded slice.
    fn slice_bytes(&self) -> usize {
        self.width() as usize * self.height() as usize * 3 * self.sample_kind().bytes()
    }
    /// Number of slices (lights × views).
    fn slice_count(&self) -> usize {
        self.lights().len() * self.views().len()
    }
}

/// Opens the dataset at `dir` (a folder with `btf.json`, a UBO2003 folder of images, or a Bonn
/// `.btf` file).
pub fn open(dir: &Path) -> Result<Box<dyn SliceSource>, BtfError> {
    open_with(dir, None)
}

/// [`open`], overriding the channel encoding of integer images.
pub fn open_with(dir: &Path, encoding: Option<Encoding>) -> Result<Box<dyn SliceSource>, BtfError> {
    let meta = std::fs::metadata(dir).map_err(|e| BtfError::io(dir, &e))?;
    if !meta.is_dir() {
        // A file is a Bonn .btf; anything else (a FIFO, a device) is refused there by name.
        return Ok(Box::new(crate::ubo2014::Ubo2014File::open(dir)?));
    }
    let mut f = Ubo2003Folder::open(dir)?;
    if let Some(e) = encoding {
        f.set_encoding(e);
    }
    Ok(Box::new(f))
}
