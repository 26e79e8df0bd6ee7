//! Reading a texture file a band of rows at a time, without holding the whole texture.
//!
//! Both containers store their one level as slices one after another, each slice as
//! rows of blocks (4×4 texels for BC formats, 1×1 otherwise), tightly packed; so the
//! rows `y0..y1` of slice `z` (`y0` a multiple of the block height) are one contiguous
//! run of bytes. [`TextureRows::open`] checks the header fields that locate and size
//! that data against what the caller expects (magic, format, width, height, slice
//! count, one level, one face, no supercompression, and a data length exactly the one
//! those imply, ending the file); it does not check the KTX2 data format descriptor or
//! key/value data that [`super::read_texture`] also checks.
//!
//! [`TextureWriter`] is the other direction: the header of either container depends on
//! the sizes alone ([`super::dds::dds_header`], [`super::ktx2::ktx2_header`]), so it is
//! written first and the texel data appended a band at a time, in file order; the file
//! is the one [`super::write_texture`] writes for the whole texture, byte for byte.

use super::{bad, le_u32, le_u64};
use crate::error::{Error, Result};
use crate::texture::{Texture, TextureFormat, TextureShape};
use std::fs::File;
use std::io::{Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};

/// An open texture file whose data can be read a band of rows at a time.
pub struct TextureRows {
    path: PathBuf,
    file: File,
    format: TextureFormat,
    width: u32,
    height: u32,
    data_offset: u64,
    slice_bytes: u64,
}

impl TextureRows {
    /// Opens the DDS or KTX2 file `path` (by its extension) and checks that it holds one
    /// `format` level of `dims` = width × height × slices texels.
    pub fn open(path: &Path, format: TextureFormat, dims: [u32; 3]) -> Result<TextureRows> {
        let mut file = File::open(path).map_err(|e| Error::io(path, e))?;
        let len = file.metadata().map_err(|e| Error::io(path, e))?.len();
        let mut head = Vec::new();
        (&mut file)
            .take(152)
            .read_to_end(&mut head)
            .map_err(|e| Error::io(path, e))?;
        let expect = |off: usize, field: &str, want: u32, got: u32| -> Result<()> {
            if want == got {
                Ok(())
            } else {
                Err(bad(path, off, field, want.to_string(), got.to_string()))
            }
        };
        let [w, h, d] = dims;
        let data_offset = match super::ContainerKind::from_path(path)? {
            super::ContainerKind::Dds => {
                expect(0, "magic", 0x2053_4444, le_u32(&head, 0, path, "magic")?)?;
                let dxgi = super::dds::dxgi_format_number(format);
                expect(
                    128,
                    "dxgiFormat",
                    dxgi,
                    le_u32(&head, 128, path, "dxgiFormat")?,
                )?;
                expect(16, "dwWidth", w, le_u32(&head, 16, path, "dwWidth")?)?;
                expect(12, "dwHeight", h, le_u32(&head, 12, path, "dwHeight")?)?;
                let mips = le_u32(&head, 28, path, "dwMipMapCount")?.max(1);
                expect(28, "dwMipMapCount", 1, mips)?;
                // Slices: the depth of a volume, or the array size of a 2D array.
                let depth = le_u32(&head, 24, path, "dwDepth")?.max(1);
                let layers = le_u32(&head, 140, path, "arraySize")?.max(1);
                expect(24, "dwDepth × arraySize", d, depth * layers)?;
                super::dds::DDS_DATA_OFFSET as u64
            }
            super::ContainerKind::Ktx2 => {
                if head.get(..12) != Some(&super::ktx2::KTX2_IDENTIFIER[..]) {
                    return Err(bad(
                        path,
                        0,
                        "identifier",
                        "«KTX 20»\\r\\n\\x1A\\n",
                        "other bytes",
                    ));
                }
                let vk = super::ktx2::vk_format(format);
                expect(12, "vkFormat", vk, le_u32(&head, 12, path, "vkFormat")?)?;
                expect(20, "pixelWidth", w, le_u32(&head, 20, path, "pixelWidth")?)?;
                expect(
                    24,
                    "pixelHeight",
                    h,
                    le_u32(&head, 24, path, "pixelHeight")?,
                )?;
                let depth = le_u32(&head, 28, path, "pixelDepth")?.max(1);
                let layers = le_u32(&head, 32, path, "layerCount")?.max(1);
                expect(28, "pixelDepth × layerCount", d, depth * layers)?;
                expect(36, "faceCount", 1, le_u32(&head, 36, path, "faceCount")?)?;
                expect(40, "levelCount", 1, le_u32(&head, 40, path, "levelCount")?)?;
                let scheme = le_u32(&head, 44, path, "supercompressionScheme")?;
                expect(44, "supercompressionScheme", 0, scheme)?;
                le_u64(&head, 80, path, "levels[0].byteOffset")?
            }
        };
        let surface = format
            .surface_bytes(w, h)
            .ok_or_else(|| Error::Unsupported(format!("a {w}×{h} {format} texture")))?
            as u64;
        let data = surface * u64::from(d);
        if data_offset.checked_add(data) != Some(len) {
            return Err(Error::input(
                path,
                format!("byte {data_offset}"),
                format!("{data} bytes of texels ending the file"),
                format!("a file of {len} bytes"),
            ));
        }
        Ok(TextureRows {
            path: path.to_path_buf(),
            file,
            format,
            width: w,
            height: h,
            data_offset,
            slice_bytes: surface,
        })
    }

    /// Rows `y0..y1` of slice `z` as a 2D texture of `width × (y1 − y0)` texels; `y0`
    /// must be a multiple of the format's block height and `y1` one too or the height.
    pub fn rows(&mut self, z: u32, y0: u32, y1: u32) -> Result<Texture> {
        let (_, bh) = self.format.block_dims();
        debug_assert!(
            y0.is_multiple_of(bh) && (y1.is_multiple_of(bh) || y1 == self.height) && y0 < y1
        );
        let row = self.format.row_bytes(self.width).expect("checked by open") as u64;
        let off = self.data_offset + u64::from(z) * self.slice_bytes + u64::from(y0 / bh) * row;
        let bytes = self
            .format
            .surface_bytes(self.width, y1 - y0)
            .expect("checked by open");
        let mut data = vec![0u8; bytes];
        self.file
            .seek(SeekFrom::Start(off))
            .and_then(|_| self.file.read_exact(&mut data))
            .map_err(|e| Error::io(&self.path, e))?;
        Texture::new(self.format, self.width, y1 - y0, TextureShape::Tex2D, data)
    }
}

/// A texture file written a band of rows at a time, in the order of its data (slice by
/// slice, rows of blocks top to bottom). The file is not atomic on its own: it is meant
/// for a folder that is moved into place as a whole ([`crate::fsio::OutputSet`]).
pub struct TextureWriter {
    path: PathBuf,
    w: std::io::BufWriter<File>,
    left: u64,
}

impl TextureWriter {
    /// Creates `path` (DDS or KTX2 by its extension) for a `format` texture of `width`
    /// × `height` × `shape` and writes its header.
    pub fn create(
        path: &Path,
        format: TextureFormat,
        width: u32,
        height: u32,
        shape: TextureShape,
    ) -> Result<TextureWriter> {
        let head = match super::ContainerKind::from_path(path)? {
            super::ContainerKind::Dds => super::dds::dds_header(format, width, height, shape)?,
            super::ContainerKind::Ktx2 => super::ktx2::ktx2_header(
                format,
                width,
                height,
                shape,
                &[super::KeyValue::writer()],
            )?,
        };
        let left = Texture::expected_bytes(format, width, height, shape)? as u64;
        let file = File::create(path).map_err(|e| Error::io(path, e))?;
        let mut w = std::io::BufWriter::with_capacity(1 << 20, file);
        std::io::Write::write_all(&mut w, &head).map_err(|e| Error::io(path, e))?;
        Ok(TextureWriter {
            path: path.to_path_buf(),
            w,
            left,
        })
    }

    /// Appends the next `data` bytes of texels.
    pub fn write(&mut self, data: &[u8]) -> Result<()> {
        if data.len() as u64 > self.left {
            return Err(Error::Numeric(format!(
                "{}: {} more bytes of texels than the texture holds",
                self.path.display(),
                data.len() as u64 - self.left
            )));
        }
        self.left -= data.len() as u64;
        std::io::Write::write_all(&mut self.w, data).map_err(|e| Error::io(&self.path, e))
    }

    /// Flushes the file to disk; an error unless every texel was written.
    pub fn finish(self) -> Result<()> {
        if self.left != 0 {
            return Err(Error::Numeric(format!(
                "{}: {} bytes of texels missing",
                self.path.display(),
                self.left
            )));
        }
        let file = self
            .w
            .into_inner()
            .map_err(|e| Error::io(&self.path, e.into_error()))?;
        file.sync_all().map_err(|e| Error::io(&self.path, e))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every band of rows read from the file equals the same rows of the whole texture
    /// read by the full reader, for both containers, a block format and a float one.
    #[test]
    fn bands_equal_the_rows_of_the_whole_texture() {
        let d = std::env::temp_dir().join(format!("probepack-rows-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        let (w, h, n) = (6u32, 10u32, 3u32);
        for (format, shape) in [
            (TextureFormat::Bc1Unorm, TextureShape::Volume { depth: n }),
            (
                TextureFormat::Rgba16Float,
                TextureShape::Array2D { layers: n },
            ),
        ] {
            let bytes = Texture::expected_bytes(format, w, h, shape).unwrap();
            let data: Vec<u8> = (0..bytes).map(|i| (i * 7 % 251) as u8).collect();
            let tex = Texture::new(format, w, h, shape, data).unwrap();
            for ext in ["dds", "ktx2"] {
                let p = d.join(format!("t.{ext}"));
                super::super::write_texture(&p, &tex).unwrap();
                let mut r = TextureRows::open(&p, format, [w, h, n]).unwrap();
                let (_, bh) = format.block_dims();
                let row = format.row_bytes(w).unwrap();
                for z in 0..n {
                    for y0 in (0..h).step_by(bh as usize * 2) {
                        let y1 = (y0 + 2 * bh).min(h);
                        let got = r.rows(z, y0, y1).unwrap();
                        let s = tex.slice(z).unwrap();
                        let a = (y0 / bh) as usize * row;
                        assert_eq!(got.data, &s[a..a + got.data.len()], "{ext} {format}");
                    }
                }
                // Written a band at a time: the file write_texture writes.
                let q = d.join(format!("w.{ext}"));
                let mut tw = TextureWriter::create(&q, format, w, h, shape).unwrap();
                for z in 0..n {
                    let s = tex.slice(z).unwrap();
                    let (a, b) = s.split_at(row);
                    tw.write(a).unwrap();
                    tw.write(b).unwrap();
                }
                assert!(tw.write(&[0]).is_err(), "past the end");
                tw.finish().unwrap();
                assert_eq!(std::fs::read(&q).unwrap(), std::fs::read(&p).unwrap());
                // A wrong expectation is bad input naming the file.
                let e = TextureRows::open(&p, format, [w, h, n + 1]).err().unwrap();
                assert!(e.to_string().contains("t."), "{e}");
            }
        }
        std::fs::remove_dir_all(&d).unwrap();
    }
}
