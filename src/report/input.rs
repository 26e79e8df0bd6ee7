//! Reading a report's input: probe data in any format `convert` reads, or an HDR
//! environment map.

use super::Input;
use crate::envmap::EnvMap;
use crate::error::Result;
use crate::io::{FormatKind, ReadOptions};
use std::path::Path;

/// The `--from` value that forces an HDR environment map.
pub const ENVMAP_FROM: &str = "envmap";

impl Input {
    /// Reads `path` for a report. `from` is a format name ([`FormatKind::from_name`])
    /// or [`ENVMAP_FROM`]; without it, a `.hdr` file is an environment map and an
    /// `.exr` that is not a coefficient volume is tried as one (the volume reader's
    /// error is returned when neither reads). Probe data is made canonical
    /// ([`crate::io::canonical`]).
    pub fn read(path: &Path, from: Option<&str>, read: &ReadOptions) -> Result<Input> {
        let ext = path
            .extension()
            .map(|e| e.to_string_lossy().to_ascii_lowercase())
            .unwrap_or_default();
        let as_map = from == Some(ENVMAP_FROM) || (from.is_none() && ext == "hdr");
        if as_map {
            let (map, _) = EnvMap::read(path, read.non_finite)?;
            return Ok(Input::EnvMap(Box::new(map)));
        }
        let kind = from.map(FormatKind::from_name).transpose()?;
        let loaded = match crate::io::read(path, kind, read) {
            Ok(l) => l,
            Err(e) if ext == "exr" && kind.is_none() => {
                // Not a coefficient volume: try it as an environment map.
                return match EnvMap::read(path, read.non_finite) {
                    Ok((map, _)) => Ok(Input::EnvMap(Box::new(map))),
                    Err(_) => Err(e),
                };
            }
            Err(e) => return Err(e),
        };
        let data = crate::io::canonical(loaded.data)?;
        let meta = crate::pack::pipeline::volume_meta(&data);
        let set = data.set();
        Ok(Input::Probes {
            encoding: set.encoding.clone(),
            coeffs: set.coeffs.clone(),
            dims: meta.dims,
            valid: meta.valid,
            convention: set.convention,
        })
    }
}
