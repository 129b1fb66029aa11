//! Checks that keep the gltf crate (1.4.1) from panicking or misreading on malformed files.
//!
//! Each guard refuses, with a message naming the object, an input on which the crate would index,
//! slice or subtract unchecked (the `scene` fuzz target exercises them). They live together so
//! that each can be deleted here once the crate checks the same thing itself.

/// A GLB whose header declares a total length below the 12-byte header: the crate subtracts the
/// header size from it unchecked.
pub(super) fn glb_length_error(bytes: &[u8]) -> Option<String> {
    let &[a, b, c, d] = bytes.get(8..12).filter(|_| bytes.starts_with(b"glTF"))? else {
        return None;
    };
    let length = u32::from_le_bytes([a, b, c, d]);
    (length < 12).then(|| {
        format!(
            "the GLB header declares a total length of {length} bytes, less than the header \
             itself; the file is corrupt: re-export it"
        )
    })
}

/// A mesh attribute naming an accessor the file does not have: the crate's validation indexes the
/// POSITION accessor before checking that it exists, so this reads the raw, unvalidated document.
pub(super) fn attribute_index_error(bytes: &[u8]) -> Option<String> {
    let raw = gltf::Gltf::from_slice_without_validation(bytes).ok()?;
    let json = raw.document.as_json();
    for (m, mesh) in json.meshes.iter().enumerate() {
        for (p, prim) in mesh.primitives.iter().enumerate() {
            if let Some(a) = prim
                .attributes
                .values()
                .find(|a| a.value() >= json.accessors.len())
            {
                return Some(format!(
                    "mesh {m} primitive {p} uses accessor {}, but the file has {} accessors; \
                     the file is corrupt: re-export it",
                    a.value(),
                    json.accessors.len()
                ));
            }
        }
    }
    None
}

/// An image without the mimeType (bufferView images) or uri the specification requires:
/// `Image::source` unwraps them.
pub(super) fn image_source_error(doc: &gltf::Document) -> Option<String> {
    for (i, img) in doc.as_json().images.iter().enumerate() {
        let problem = match (&img.buffer_view, &img.mime_type, &img.uri) {
            (Some(_), None, _) => "has a bufferView but no mimeType (image/png or image/jpeg)",
            (None, _, None) => "has neither a uri nor a bufferView",
            _ => continue,
        };
        return Some(format!(
            "image {i} {problem}; the file is invalid: re-export it"
        ));
    }
    None
}

/// A bufferView image whose view runs past the data actually loaded: the crate slices the buffer
/// unchecked.
pub(super) fn image_view_error(
    img: &gltf::Image,
    buffers: &[gltf::buffer::Data],
) -> Option<String> {
    let gltf::image::Source::View { view, .. } = img.source() else {
        return None;
    };
    let have = buffers.get(view.buffer().index()).map_or(0, |b| b.0.len());
    let end = view.offset().checked_add(view.length());
    end.is_none_or(|e| e > have).then(|| {
        format!(
            "image {} lies in bufferView {} at bytes {}..{}, past the end of its {have}-byte buffer; \
             the file is corrupt: re-export it",
            img.index(),
            view.index(),
            view.offset(),
            view.offset().saturating_add(view.length())
        )
    })
}

/// The first attribute or index accessor whose type the glTF specification forbids for it: the
/// crate's reader asserts (debug builds) or misreads (release builds) such an accessor.
pub(super) fn accessor_type_error(prim: &gltf::Primitive) -> Option<String> {
    use gltf::Semantic;
    use gltf::accessor::{DataType, Dimensions};
    for (semantic, acc) in prim.attributes() {
        let (dims, ty) = (acc.dimensions(), acc.data_type());
        let (ok, want) = match semantic {
            Semantic::Positions | Semantic::Normals => (
                dims == Dimensions::Vec3 && ty == DataType::F32,
                "VEC3 FLOAT",
            ),
            Semantic::Tangents => (
                dims == Dimensions::Vec4 && ty == DataType::F32,
                "VEC4 FLOAT",
            ),
            Semantic::TexCoords(_) => (
                dims == Dimensions::Vec2
                    && matches!(ty, DataType::F32 | DataType::U8 | DataType::U16),
                "VEC2 FLOAT, UNSIGNED_BYTE or UNSIGNED_SHORT",
            ),
            _ => (true, ""),
        };
        if !ok {
            return Some(format!(
                "attribute {semantic:?} uses accessor {} of type {dims:?} {ty:?}, but glTF requires {want}",
                acc.index()
            ));
        }
    }
    if let Some(acc) = prim.indices()
        && (acc.dimensions() != Dimensions::Scalar
            || !matches!(
                acc.data_type(),
                DataType::U8 | DataType::U16 | DataType::U32
            ))
    {
        return Some(format!(
            "indices use accessor {} of type {:?} {:?}, but glTF requires SCALAR UNSIGNED_BYTE, UNSIGNED_SHORT or UNSIGNED_INT",
            acc.index(),
            acc.dimensions(),
            acc.data_type()
        ));
    }
    None
}

/// Why reading accessor `acc` would go outside its data, if it would: each element, sparse index
/// and sparse value must lie inside its buffer view, and each view inside its buffer. The crate's
/// reader indexes and subtracts unchecked (a stride below the element size, a count of zero, a
/// view past its buffer); animation samplers are read through it too.
pub(crate) fn accessor_layout_error(
    acc: &gltf::Accessor,
    buffer_len: &dyn Fn(gltf::Buffer) -> usize,
) -> Option<String> {
    let id = acc.index();
    // Bytes `count` elements of `size` bytes at `offset` with `stride` span, if that fits in usize.
    let span = |offset: usize, count: usize, size: usize, stride: usize| {
        stride
            .checked_mul(count.checked_sub(1)?)?
            .checked_add(size)?
            .checked_add(offset)
    };
    let check_view = |what: &str,
                      view: gltf::buffer::View,
                      offset: usize,
                      count: usize,
                      size: usize|
     -> Option<String> {
        let stride = view.stride().unwrap_or(size);
        if stride < size {
            return Some(format!(
                "accessor {id}: {what} has a byteStride of {stride} bytes, less than its {size}-byte elements"
            ));
        }
        if count == 0 {
            return Some(format!("accessor {id}: {what} has a count of 0"));
        }
        let fits_view = span(offset, count, size, stride).is_some_and(|end| end <= view.length());
        if !fits_view {
            return Some(format!(
                "accessor {id}: {what} ({count} × {size} bytes, stride {stride}, offset {offset}) does not fit \
                 in bufferView {} of {} bytes",
                view.index(),
                view.length()
            ));
        }
        let have = buffer_len(view.buffer());
        if view
            .offset()
            .checked_add(view.length())
            .is_none_or(|end| end > have)
        {
            return Some(format!(
                "bufferView {} (bytes {}..+{}) runs past the end of buffer {} ({have} bytes)",
                view.index(),
                view.offset(),
                view.length(),
                view.buffer().index()
            ));
        }
        None
    };
    if acc.count() == 0 {
        return Some(format!("accessor {id} has a count of 0"));
    }
    if let Some(view) = acc.view()
        && let Some(e) = check_view("the data", view, acc.offset(), acc.count(), acc.size())
    {
        return Some(e);
    }
    if let Some(sparse) = acc.sparse() {
        let n = sparse.count();
        let idx = sparse.indices();
        let vals = sparse.values();
        return check_view(
            "the sparse indices",
            idx.view(),
            idx.offset(),
            n,
            idx.index_type().size(),
        )
        .or_else(|| {
            check_view(
                "the sparse values",
                vals.view(),
                vals.offset(),
                n,
                acc.size(),
            )
        });
    }
    None
}
