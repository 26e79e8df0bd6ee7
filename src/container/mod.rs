//! GPU texture files: DDS (with the DX10 header) and KTX2, writers and readers.
//!
//! Both writers store one mip level of a [`Texture`] in any [`TextureFormat`], as a
//! 2D texture, a 2D array or a volume; both readers accept exactly what the writers
//! produce (and equivalent files from other tools), validate every field they rely on
//! and return an [`Error::Input`] naming the file, the byte
//! offset and field, and what was expected. Sizes read from a header are checked
//! against the file size before anything is allocated.
//!
//! Every output goes through [`crate::fsio::write_atomic`]: a failed write leaves no
//! file behind (and an existing file untouched).
//!
//! Layout of the data in both files is the [`Texture`] layout: slices one after
//! another, each a tightly packed surface of block rows. BC blocks of a volume are
//! 4×4×1 per depth slice.
//!
//! [`Texture`]: crate::texture::Texture
//! [`TextureFormat`]: crate::texture::TextureFormat

pub mod dds;
pub mod ktx2;
pub mod rows;

pub use self::dds::{decode_dds, encode_dds, read_dds, write_dds};
pub use self::ktx2::{
    decode_ktx2, decode_ktx2_with_key_values, encode_ktx2, read_ktx2, write_ktx2, write_ktx2_with,
    KeyValue,
};

use crate::error::{Error, Result};
use crate::texture::Texture;
use std::path::Path;

/// A texture file type.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ContainerKind {
    /// DirectDraw Surface with the DX10 extension header.
    Dds,
    /// Khronos KTX 2.0.
    Ktx2,
}

impl ContainerKind {
    /// Every container, in help order.
    pub const ALL: [ContainerKind; 2] = [ContainerKind::Dds, ContainerKind::Ktx2];

    /// The name and file extension (`dds`, `ktx2`).
    pub fn name(self) -> &'static str {
        match self {
            ContainerKind::Dds => "dds",
            ContainerKind::Ktx2 => "ktx2",
        }
    }

    /// The names, comma separated (for help texts and errors).
    pub fn names() -> String {
        crate::error::join_names(Self::ALL.map(Self::name))
    }

    /// The kind named by a file's extension (`.dds`, `.ktx2`, any case).
    pub fn from_path(path: &Path) -> Result<ContainerKind> {
        let ext = path
            .extension()
            .map(|e| e.to_string_lossy().to_ascii_lowercase())
            .unwrap_or_default();
        match ext.as_str() {
            "dds" => Ok(ContainerKind::Dds),
            "ktx2" => Ok(ContainerKind::Ktx2),
            _ => Err(Error::UnknownName {
                kind: "texture file extension",
                name: ext,
                known: Self::names(),
            }),
        }
    }
}

impl std::str::FromStr for ContainerKind {
    type Err = Error;
    fn from_str(s: &str) -> Result<ContainerKind> {
        Self::ALL
            .into_iter()
            .find(|k| k.name() == s)
            .ok_or_else(|| Error::UnknownName {
                kind: "container",
                name: s.to_string(),
                known: Self::names(),
            })
    }
}

impl std::fmt::Display for ContainerKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Writes `tex` to `path` as DDS or KTX2, chosen by the extension.
pub fn write_texture(path: &Path, tex: &Texture) -> Result<()> {
    match ContainerKind::from_path(path)? {
        ContainerKind::Dds => write_dds(path, tex),
        ContainerKind::Ktx2 => write_ktx2(path, tex),
    }
}

/// Reads a DDS or KTX2 file, chosen by the extension.
pub fn read_texture(path: &Path) -> Result<Texture> {
    match ContainerKind::from_path(path)? {
        ContainerKind::Dds => read_dds(path),
        ContainerKind::Ktx2 => read_ktx2(path),
    }
}

/// Reads a little-endian u32 at `off`, or an error naming `field` if the file ends.
/// The error for a bad field at byte `off` of a container file.
pub(crate) fn bad(
    file: &Path,
    off: usize,
    field: &str,
    expected: impl Into<String>,
    found: impl Into<String>,
) -> Error {
    Error::input(file, format!("byte {off} ({field})"), expected, found)
}

pub(crate) fn le_u32(bytes: &[u8], off: usize, file: &Path, field: &str) -> Result<u32> {
    bytes
        .get(off..off.saturating_add(4))
        .and_then(|b| b.try_into().ok())
        .map(u32::from_le_bytes)
        .ok_or_else(|| truncated(file, off, field, bytes.len()))
}

/// Reads a little-endian u64 at `off`, or an error naming `field` if the file ends.
pub(crate) fn le_u64(bytes: &[u8], off: usize, file: &Path, field: &str) -> Result<u64> {
    bytes
        .get(off..off.saturating_add(8))
        .and_then(|b| b.try_into().ok())
        .map(u64::from_le_bytes)
        .ok_or_else(|| truncated(file, off, field, bytes.len()))
}

pub(crate) fn truncated(file: &Path, off: usize, field: &str, len: usize) -> Error {
    Error::input(
        file,
        format!("byte {off} ({field})"),
        format!("{field} inside the file"),
        format!("end of file at byte {len}"),
    )
}
