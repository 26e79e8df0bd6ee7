//! Helpers shared by integration tests (`mod common;` in each that uses them).

use probepack::io::{self, FormatKind, ProbeData};
use probepack::probe::{AxisOrder, Convention, ProbeSet, ProbeVolume};
use std::path::{Path, PathBuf};

/// Writes `dir/scene.ppvol`: a canonical SH3 volume of `dims` probes (x fastest), unit
/// spacing at the origin, `coeffs` probe-major (27 per probe), `valid` per probe.
pub fn write_sh3_volume(dir: &Path, dims: [u32; 3], coeffs: Vec<f32>, valid: Vec<bool>) -> PathBuf {
    let set = ProbeSet::new("sh3", Convention::canonical(), coeffs, 27, None).unwrap();
    let vol = ProbeVolume::new(
        set,
        dims,
        [0.0; 3],
        [1.0; 3],
        AxisOrder::Xyz,
        valid,
        Path::new("<test>"),
    )
    .unwrap();
    let p = dir.join("scene.ppvol");
    io::write(
        &p,
        FormatKind::NativeBin,
        &ProbeData::Volume(vol),
        &Default::default(),
    )
    .unwrap();
    p
}
