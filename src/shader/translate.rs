//! Validation and translation of the generated WGSL with `naga` (its types stay in here).

use crate::error::{Error, Result};

/// A shading language `naga` writes for us.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Lang {
    /// WGSL: the generated source, validated by naga.
    Wgsl,
    /// HLSL, shader model 5.1.
    Hlsl,
    /// GLSL 4.50 core (compute entry point).
    Glsl,
    /// Metal Shading Language 2.0.
    Msl,
}

impl Lang {
    /// Every language, in CLI order.
    pub const ALL: [Lang; 4] = [Lang::Wgsl, Lang::Hlsl, Lang::Glsl, Lang::Msl];

    /// CLI name.
    pub fn name(self) -> &'static str {
        match self {
            Lang::Wgsl => "wgsl",
            Lang::Hlsl => "hlsl",
            Lang::Glsl => "glsl",
            Lang::Msl => "msl",
        }
    }

    /// By CLI name.
    pub fn from_name(s: &str) -> Result<Lang> {
        Lang::ALL
            .into_iter()
            .find(|l| l.name() == s)
            .ok_or_else(|| Error::UnknownName {
                kind: "shader language (naga here writes these)",
                name: s.into(),
                known: "wgsl, hlsl, glsl, msl".into(),
            })
    }
}

/// The entry point every generated shader has.
pub const BATCH_ENTRY: &str = "probe_lookup_batch";

fn failed(entry: &str, what: &str, msg: String) -> Error {
    Error::Unsupported(format!("shader {entry}: {what}: {msg}"))
}

/// Parses and validates `src` (WGSL) and writes it in `lang`.
pub(super) fn translate(src: &str, lang: Lang, entry: &str) -> Result<String> {
    use naga::valid::{Capabilities, ValidationFlags, Validator};
    let module = naga::front::wgsl::parse_str(src)
        .map_err(|e| failed(entry, "WGSL parse", e.emit_to_string(src)))?;
    // The capabilities WebGPU has: what every backend can run.
    let info = Validator::new(ValidationFlags::all(), Capabilities::default())
        .validate(&module)
        .map_err(|e| failed(entry, "validation", e.emit_to_string(src)))?;
    let ep = BATCH_ENTRY.to_string();
    match lang {
        // The source itself (with its comments and names), now validated.
        Lang::Wgsl => Ok(src.to_string()),
        Lang::Hlsl => {
            let mut s = String::new();
            let options = naga::back::hlsl::Options::default();
            let pipeline = naga::back::hlsl::PipelineOptions::default();
            let mut w = naga::back::hlsl::Writer::new(&mut s, &options, &pipeline);
            w.write(&module, &info, None)
                .map_err(|e| failed(entry, "HLSL output", e.to_string()))?;
            Ok(s)
        }
        Lang::Glsl => {
            let mut s = String::new();
            let options = naga::back::glsl::Options {
                version: naga::back::glsl::Version::Desktop(450),
                ..Default::default()
            };
            let pipeline = naga::back::glsl::PipelineOptions {
                shader_stage: naga::ShaderStage::Compute,
                entry_point: ep,
                multiview: None,
            };
            let mut w = naga::back::glsl::Writer::new(
                &mut s,
                &module,
                &info,
                &options,
                &pipeline,
                naga::proc::BoundsCheckPolicies::default(),
            )
            .map_err(|e| failed(entry, "GLSL output", e.to_string()))?;
            w.write()
                .map_err(|e| failed(entry, "GLSL output", e.to_string()))?;
            Ok(s)
        }
        Lang::Msl => {
            let options = naga::back::msl::Options {
                lang_version: (2, 0),
                ..Default::default()
            };
            let pipeline = naga::back::msl::PipelineOptions::default();
            naga::back::msl::write_string(&module, &info, &options, &pipeline)
                .map(|(s, _)| s)
                .map_err(|e| failed(entry, "MSL output", e.to_string()))
        }
    }
}
