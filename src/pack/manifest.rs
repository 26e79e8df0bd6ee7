//! The manifest of a packed volume (JSON, `formats/manifest.md`): everything an engine
//! needs to load and sample the volume, and the measured error of the packing.

use super::{PackStats, PackedTexture};
use crate::codec::Transfer;
use crate::error::{Error, Result};
use std::path::{Path, PathBuf};

pub use super::records::{Manifest, ManifestTexture, PackError, MANIFEST_VERSION};

impl Manifest {
    /// Reads and checks a manifest.
    pub fn read(path: &Path) -> Result<Manifest> {
        let bytes = crate::fsio::read_file(path)?;
        Self::parse(path, &bytes)
    }

    /// Parses and checks a manifest's bytes (`path` names it in errors); the files it
    /// names are not opened ([`Manifest::check_files`] does that).
    pub fn parse(path: &Path, bytes: &[u8]) -> Result<Manifest> {
        let m: Manifest = serde_json::from_slice(bytes).map_err(|e| {
            Error::input(
                path,
                format!("line {}, column {}", e.line(), e.column()),
                "a probepack manifest",
                e.to_string(),
            )
        })?;
        if m.probepack_manifest != MANIFEST_VERSION {
            return Err(Error::input(
                path,
                "probepack_manifest",
                format!("version {MANIFEST_VERSION}"),
                m.probepack_manifest.to_string(),
            ));
        }
        let probes = m
            .dims
            .iter()
            .try_fold(1usize, |a, &d| a.checked_mul(d as usize));
        if probes.is_none_or(|p| p == 0 || p > 1 << 28) {
            return Err(Error::input(
                path,
                "dims",
                "1 to 2^28 probes",
                format!("{:?}", m.dims),
            ));
        }
        if let Some(b) = &m.bricks {
            super::bricks::check(path, m.dims, b)?;
        }
        m.check_fields(path)?;
        let antipodal = super::Layout::of_manifest(&m, path)? == super::Layout::Antipodal;
        let [x, y, z] = m.dims;
        let (size, what) = if antipodal {
            (
                [x, y, 2 * z],
                "the dims with twice the depth: antipodal halves",
            )
        } else {
            (m.dims, "the dims")
        };
        for (i, t) in m.textures.iter().enumerate() {
            if t.size != size {
                return Err(Error::input(
                    path,
                    format!("textures[{i}].size"),
                    format!("{size:?} ({what})"),
                    format!("{:?}", t.size),
                ));
            }
            if t.far.is_some() != antipodal {
                return Err(Error::input(
                    path,
                    format!("textures[{i}].far"),
                    "a far half exactly when the manifest's layout is antipodal",
                    if antipodal { "none" } else { "a far half" },
                ));
            }
            let far = t.far.iter().flat_map(|f| f.channels.iter().flatten());
            if t.slot
                .channels
                .iter()
                .flatten()
                .chain(far)
                .any(|&c| c >= m.coeffs_per_probe)
            {
                return Err(Error::input(
                    path,
                    format!("textures[{i}].channels"),
                    format!("offsets below {}", m.coeffs_per_probe),
                    format!("{:?}", t.slot.channels),
                ));
            }
            match (&t.file, t.constant) {
                (Some(f), None) if is_plain_name(f) => {}
                (None, Some(c)) if c.iter().all(|v| v.is_finite()) => {}
                _ => {
                    return Err(Error::input(
                        path,
                        format!("textures[{i}]"),
                        "either a plain file name beside the manifest or a finite constant",
                        format!("file {:?}, constant {:?}", t.file, t.constant),
                    ))
                }
            }
        }
        Ok(m)
    }

    /// The fields checked against each other (called by [`Manifest::read`]): the
    /// container, the storage of every texture, the encoding's values per probe and
    /// colour space, the texture count against the encoding's layout, and the validity
    /// file's name.
    fn check_fields(&self, path: &Path) -> Result<()> {
        let bad = |field: &str, expected: String, found: String| {
            Err(Error::input(path, field, expected, found))
        };
        if self.container != "dds" && self.container != "ktx2" {
            return bad("container", "dds or ktx2".into(), self.container.clone());
        }
        if let Some(v) = &self.validity {
            if !is_plain_name(v) {
                return bad(
                    "validity",
                    "a plain file name beside the manifest".into(),
                    v.clone(),
                );
            }
        }
        if self.bricks.is_some() {
            return Ok(());
        }
        let enc = crate::encoding::Encoding::from_name(&self.encoding)
            .map_err(|e| Error::input(path, "encoding", "a known encoding", e.to_string()))?;
        if self.coeffs_per_probe != enc.coeffs_per_probe() {
            return bad(
                "coeffs_per_probe",
                format!(
                    "{} (the values per probe of {})",
                    enc.coeffs_per_probe(),
                    self.encoding
                ),
                self.coeffs_per_probe.to_string(),
            );
        }
        let space = match enc.space() {
            crate::encoding::ColorSpace::Rgb => "rgb",
            crate::encoding::ColorSpace::YCoCg => "ycocg",
        };
        if self.color_space != space {
            return bad(
                "color_space",
                format!("{space} (the colour space of {})", self.encoding),
                self.color_space.clone(),
            );
        }
        let storage = super::Storage::from_name(&self.storage)
            .map_err(|e| Error::input(path, "storage", "a known storage", e.to_string()))?;
        // A normalised layout names a scale texture; its value textures are in the
        // layout's value storage.
        match (storage.normalised(), &self.probe_scale) {
            (Some(_), Some(s)) if is_plain_name(&s.file) => {}
            (None, None) => {}
            (n, s) => {
                return bad(
                    "probe_scale",
                    match n {
                        Some(_) => format!(
                        "a scale texture (a plain file name beside the manifest) for storage {}",
                        self.storage
                    ),
                        None => format!("none (storage {} has no scale texture)", self.storage),
                    },
                    format!("{:?}", s.as_ref().map(|s| &s.file)),
                )
            }
        }
        let storage = storage.values();
        let mut slots = super::layout(&enc).len();
        if self.layout.is_some()
            && super::Layout::of_manifest(self, path)? == super::Layout::Antipodal
        {
            slots = super::antipodal::pairs(&enc)
                .map_err(|e| {
                    Error::input(
                        path,
                        "layout",
                        "an encoding with antipodal lobes",
                        e.to_string(),
                    )
                })?
                .len();
        }
        if self.textures.is_empty() || self.textures.len() > slots {
            return bad(
                "textures",
                format!("1 to {slots} textures (the layout of {})", self.encoding),
                format!("{} entries", self.textures.len()),
            );
        }
        for (i, t) in self.textures.iter().enumerate() {
            if t.format != storage.name() {
                return bad(
                    &format!("textures[{i}].format"),
                    format!("{} (the manifest's storage)", storage.name()),
                    t.format.clone(),
                );
            }
            if let Some(f) = &t.file {
                let ext = Path::new(f)
                    .extension()
                    .map(|e| e.to_string_lossy().to_ascii_lowercase());
                if ext.as_deref() != Some(self.container.as_str()) {
                    return bad(
                        &format!("textures[{i}].file"),
                        format!("a .{} file (the manifest's container)", self.container),
                        f.clone(),
                    );
                }
            }
        }
        Ok(())
    }

    /// Checks the files the manifest names before anything is read from them: each is
    /// a regular file beside the manifest, a texture starts with its container's magic
    /// and is at least as long as its texels need, and the validity file holds one byte
    /// per probe. `path` is the manifest's own path.
    pub fn check_files(&self, path: &Path) -> Result<()> {
        let dir = path.parent().unwrap_or(Path::new("."));
        let probes = self.probes() as u64;
        let mut files: Vec<(String, &str, u64)> = Vec::new();
        for t in &self.textures {
            if let Some(f) = &t.file {
                // An antipodal texture holds two lobes per probe.
                let halves = if t.far.is_some() { 2.0 } else { 1.0 };
                let need = super::Storage::from_name(&t.format)
                    .map(|s| (s.bytes_per_texel() * halves * probes as f64) as u64)
                    .unwrap_or(0);
                files.push((f.clone(), t.format.as_str(), need));
            }
        }
        if let Some(s) = &self.probe_scale {
            files.push((s.file.clone(), s.format.as_str(), 2 * probes));
        }
        if let Some(b) = &self.bricks {
            for g in &b.groups {
                for t in &g.textures {
                    if let Some(f) = &t.file {
                        if !is_plain_name(f) {
                            return Err(Error::input(
                                path,
                                "bricks.groups[].textures[].file",
                                "a plain file name beside the manifest",
                                f.clone(),
                            ));
                        }
                        files.push((f.clone(), t.format.as_str(), 0));
                    }
                }
            }
        }
        for (f, format, need) in &files {
            let fp = dir.join(f);
            let meta = std::fs::metadata(&fp).map_err(|e| Error::io(&fp, e))?;
            if !meta.is_file() {
                return Err(Error::input(
                    &fp,
                    "",
                    "a regular file",
                    "not a regular file",
                ));
            }
            if meta.len() < *need {
                return Err(Error::input(
                    &fp,
                    "",
                    format!(
                        "at least {need} bytes (a {format} texture of {:?})",
                        self.dims
                    ),
                    format!("{} bytes", meta.len()),
                ));
            }
            let mut head = [0u8; 12];
            let n = {
                use std::io::Read;
                let mut file = std::fs::File::open(&fp).map_err(|e| Error::io(&fp, e))?;
                let mut n = 0;
                while n < head.len() {
                    match file.read(&mut head[n..]).map_err(|e| Error::io(&fp, e))? {
                        0 => break,
                        k => n += k,
                    }
                }
                n
            };
            let (magic, name): (&[u8], &str) = if self.container == "ktx2" {
                (&KTX2_MAGIC, "KTX2")
            } else {
                (b"DDS ", "DDS")
            };
            if !head[..n].starts_with(magic) {
                return Err(Error::input(
                    &fp,
                    "byte 0",
                    format!(
                        "the {name} magic (the manifest's container is {})",
                        self.container
                    ),
                    format!("{:02x?}", &head[..n.min(magic.len())]),
                ));
            }
        }
        if let Some(v) = &self.validity {
            let vp = dir.join(v);
            let meta = std::fs::metadata(&vp).map_err(|e| Error::io(&vp, e))?;
            if !meta.is_file() || meta.len() != probes {
                return Err(Error::input(
                    &vp,
                    "",
                    format!("a regular file of {probes} bytes (one per probe)"),
                    format!("{} bytes", meta.len()),
                ));
            }
        }
        Ok(())
    }

    /// Probe count.
    pub fn probes(&self) -> usize {
        self.dims.iter().map(|&d| d as usize).product()
    }
}

/// The first 12 bytes of every KTX2 file.
const KTX2_MAGIC: [u8; 12] = [
    0xAB, 0x4B, 0x54, 0x58, 0x20, 0x32, 0x30, 0xBB, 0x0D, 0x0A, 0x1A, 0x0A,
];

/// True for a plain file name: one normal path component (no folder, no `..`, not
/// absolute), so the file lies beside the manifest.
pub fn is_plain_name(name: &str) -> bool {
    let mut c = Path::new(name).components();
    matches!(
        (c.next(), c.next()),
        (Some(std::path::Component::Normal(_)), None)
    ) && !name.contains(['/', '\\'])
}

/// Everything `write_packed` needs besides the textures.
#[derive(Debug, Clone)]
pub struct VolumeMeta {
    /// Probes along x, y, z.
    pub dims: [u32; 3],
    /// Origin.
    pub origin: [f32; 3],
    /// Spacing.
    pub spacing: [f32; 3],
    /// Convention (JSON).
    pub convention: serde_json::Value,
    /// Validity flags, one per probe.
    pub valid: Option<Vec<bool>>,
    /// Single chroma of a mono-packed scene.
    pub mono_chroma: Option<[f32; 3]>,
    /// The textures' layout (per lobe, or antipodal pairs in double depth).
    pub layout: super::Layout,
}

/// Writes textures (`{stem}_{name}.{container}`), the validity file and the manifest
/// `{stem}.json` into `dir` (created if missing). Every file is written atomically and
/// the manifest last, so a failure never leaves a manifest pointing at missing files.
#[allow(clippy::too_many_arguments)]
pub fn write_packed(
    dir: &Path,
    stem: &str,
    encoding: &crate::encoding::Encoding,
    meta: &VolumeMeta,
    storage: super::Storage,
    container: &str,
    profile: &str,
    textures: &[PackedTexture],
    scale: Option<&crate::codec::normalised::Scale>,
    stats: &PackStats,
    error: Option<PackError>,
) -> Result<(PathBuf, Manifest)> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    if storage.normalised().is_some() != scale.is_some() {
        return Err(Error::Numeric(format!(
            "storage {} written {} a scale texture",
            storage.name(),
            if scale.is_some() { "with" } else { "without" }
        )));
    }
    let probe_scale = match scale {
        Some(sc) => {
            let file = format!("{stem}_scale.{container}");
            crate::container::write_texture(&dir.join(&file), &sc.texture)?;
            Some(sc.record(file))
        }
        None => None,
    };
    let mut entries = Vec::new();
    if meta.layout == super::Layout::Antipodal {
        entries = super::antipodal::write_textures(
            dir, stem, encoding, storage, container, meta.dims, textures,
        )?;
    }
    for t in textures
        .iter()
        .filter(|_| meta.layout == super::Layout::PerLobe)
    {
        let e = texture_entry(stem, container, storage, meta.dims, t, t.texture.is_some());
        if let (Some(tex), Some(file)) = (&t.texture, &e.file) {
            crate::container::write_texture(&dir.join(file), tex)?;
        }
        entries.push(e);
    }
    let validity = write_validity(dir, stem, meta.valid.as_deref())?;
    let m = volume_manifest(
        encoding,
        meta,
        storage,
        container,
        profile,
        entries,
        validity,
        stats,
        error,
        probe_scale,
    );
    let path = dir.join(format!("{stem}.json"));
    write_manifest(&path, &m)?;
    Ok((path, m))
}

/// The manifest entry of packed texture `t` (its `texture` unused: `written` says
/// whether it is a file, `{stem}_{name}.{container}`, or a constant).
pub(crate) fn texture_entry(
    stem: &str,
    container: &str,
    storage: super::Storage,
    dims: [u32; 3],
    t: &PackedTexture,
    written: bool,
) -> ManifestTexture {
    ManifestTexture {
        file: written.then(|| format!("{stem}_{}.{container}", t.slot.name)),
        constant: t.constant,
        slot: t.slot.clone(),
        format: storage.values().name().into(),
        size: dims,
        scale: t.map.scale,
        bias: t.map.bias,
        transfer: t.map.transfer.name().into(),
        far: None,
    }
}

/// The manifest of a per-volume pack whose textures are `entries` (no leave-out or
/// budget record yet).
#[allow(clippy::too_many_arguments)]
pub(crate) fn volume_manifest(
    encoding: &crate::encoding::Encoding,
    meta: &VolumeMeta,
    storage: super::Storage,
    container: &str,
    profile: &str,
    entries: Vec<ManifestTexture>,
    validity: Option<String>,
    stats: &PackStats,
    error: Option<PackError>,
    probe_scale: Option<super::records::ProbeScale>,
) -> Manifest {
    // Textures left out as constants carry the identity map; the written ones say
    // which transfer the volume uses.
    let transfer = entries
        .iter()
        .find(|t| t.file.is_some())
        .map_or(Ok(Transfer::Linear), |t| Transfer::from_name(&t.transfer))
        .unwrap_or(Transfer::Linear);
    let mut shader =
        crate::shader::entry_name(encoding, storage, transfer, meta.mono_chroma.is_some());
    let antipodal = meta.layout == super::Layout::Antipodal;
    if antipodal {
        shader.push_str(crate::shader::ANTIPODAL_SUFFIX);
    }
    Manifest {
        probepack_manifest: MANIFEST_VERSION,
        encoding: encoding.name().into(),
        coeffs_per_probe: encoding.coeffs_per_probe(),
        color_space: match encoding.space() {
            crate::encoding::ColorSpace::Rgb => "rgb".into(),
            crate::encoding::ColorSpace::YCoCg => "ycocg".into(),
        },
        dims: meta.dims,
        origin: meta.origin,
        spacing: meta.spacing,
        probe_order: "x fastest, then y, then z".into(),
        convention: meta.convention.clone(),
        storage: storage.name().into(),
        container: container.into(),
        profile: profile.into(),
        textures: entries,
        validity,
        stats: stats.clone(),
        error,
        mono_chroma: meta.mono_chroma,
        left_out: None,
        budget: None,
        bricks: None,
        shader: Some(shader),
        probe_scale,
        layout: antipodal.then(|| super::Layout::Antipodal.name().into()),
    }
}

/// Writes the validity file `{stem}_validity.u8` (one byte per probe, 1 = valid) into
/// `dir`, atomically, when there are flags; returns its name for the manifest.
pub fn write_validity(dir: &Path, stem: &str, valid: Option<&[bool]>) -> Result<Option<String>> {
    let Some(v) = valid else { return Ok(None) };
    let file = format!("{stem}_validity.u8");
    let bytes: Vec<u8> = v.iter().map(|&b| b as u8).collect();
    crate::fsio::write_atomic(&dir.join(&file), &bytes)?;
    Ok(Some(file))
}

/// Writes a manifest atomically.
pub fn write_manifest(path: &Path, m: &Manifest) -> Result<()> {
    let json = serde_json::to_vec_pretty(m)
        .map_err(|e| Error::Numeric(format!("manifest serialisation: {e}")))?;
    crate::fsio::write_atomic(path, &json)
}

/// Reads a packed volume back from its files: decodes every texture named by the
/// manifest and returns the coefficients (probe-major) and the validity flags.
pub fn read_packed(path: &Path) -> Result<(Manifest, Vec<f32>, Option<Vec<bool>>)> {
    let m = Manifest::read(path)?;
    if m.bricks.is_some() {
        return Err(Error::Unsupported(format!(
            "{}: a per-brick volume has no single encoding (read it with pack::bricks::read_bricks)",
            path.display()
        )));
    }
    let dir = path.parent().unwrap_or(Path::new("."));
    let mut decoded = Vec::new();
    let antipodal = super::Layout::of_manifest(&m, path)? == super::Layout::Antipodal;
    if antipodal {
        for l in super::antipodal::read_lobes(path, &m)? {
            let texels = match &l.texture {
                Some(t) => super::decode_texture(t, &l.map)?,
                None => vec![l.constant.unwrap_or_default(); m.probes()],
            };
            decoded.push((l.slot, texels));
        }
    }
    for (i, t) in m.textures.iter().enumerate().filter(|_| !antipodal) {
        let Some(file) = &t.file else {
            decoded.push((
                t.slot.clone(),
                vec![t.constant.unwrap_or_default(); m.probes()],
            ));
            continue;
        };
        let tp = dir.join(file);
        let tex = crate::container::read_texture(&tp)?;
        let depth = tex.shape.slices();
        if [tex.width, tex.height, depth] != m.dims
            || tex.format.name() != super::Storage::from_name(&t.format)?.format().name()
        {
            return Err(Error::input(
                &tp,
                "header",
                format!(
                    "a {} texture of {:?} (manifest textures[{i}])",
                    t.format, m.dims
                ),
                format!(
                    "{} of {}×{}×{}",
                    tex.format.name(),
                    tex.width,
                    tex.height,
                    depth
                ),
            ));
        }
        decoded.push((t.slot.clone(), super::decode_texture(&tex, &t.map()?)?));
    }
    let coeffs = match m.mono_chroma {
        Some(ch) => {
            let n = m.coeffs_per_probe / 3;
            let scalar = super::unpack(m.probes(), n, &decoded)?;
            scalar
                .iter()
                .flat_map(|&v| [v * ch[0], v * ch[1], v * ch[2]])
                .collect()
        }
        None => super::unpack(m.probes(), m.coeffs_per_probe, &decoded)?,
    };
    // A normalised layout: the values times each probe's scale.
    let coeffs = match &m.probe_scale {
        Some(rec) => {
            let scale = crate::codec::normalised::Scale::read(path, rec, m.dims)?;
            let mut c = coeffs;
            crate::codec::normalised::apply_scale(&mut c, m.coeffs_per_probe, &scale);
            c
        }
        None => coeffs,
    };
    let valid = read_validity(path, &m)?;
    Ok((m, coeffs, valid))
}

/// The validity flags named by the manifest at `path`, if any.
pub fn read_validity(path: &Path, m: &Manifest) -> Result<Option<Vec<bool>>> {
    let dir = path.parent().unwrap_or(Path::new("."));
    Ok(match &m.validity {
        Some(f) => {
            let vp = dir.join(f);
            let b = crate::fsio::read_file(&vp)?;
            if b.len() != m.probes() {
                return Err(Error::input(
                    &vp,
                    "",
                    format!("{} bytes (one per probe)", m.probes()),
                    format!("{} bytes", b.len()),
                ));
            }
            if let Some(i) = b.iter().position(|&x| x > 1) {
                return Err(Error::input(
                    &vp,
                    format!("byte {i}"),
                    "0 (invalid) or 1 (valid)",
                    b[i].to_string(),
                ));
            }
            Some(b.into_iter().map(|x| x == 1).collect())
        }
        None => None,
    })
}
