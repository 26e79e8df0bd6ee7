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

/// Static counts of `probe_lookup` in a generated shader, from naga's IR: every
/// expression of the function and of the functions it calls (once per call site); a
/// loop body counts once, whatever its trip count.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct StaticCounts {
    /// Texture sample and load expressions.
    pub texture_fetches: usize,
    /// Arithmetic, comparison, select, built-in math and conversion expressions.
    pub alu_ops: usize,
    /// Loops (whose bodies count once).
    pub loops: usize,
}

impl std::ops::Add for StaticCounts {
    type Output = StaticCounts;
    fn add(self, o: StaticCounts) -> StaticCounts {
        StaticCounts {
            texture_fetches: self.texture_fetches + o.texture_fetches,
            alu_ops: self.alu_ops + o.alu_ops,
            loops: self.loops + o.loops,
        }
    }
}

/// Calls and loops of a block, recursively through nested blocks.
fn walk(block: &naga::Block, calls: &mut Vec<naga::Handle<naga::Function>>, loops: &mut usize) {
    use naga::Statement as S;
    for st in block.iter() {
        match st {
            S::Block(b) => walk(b, calls, loops),
            S::If { accept, reject, .. } => {
                walk(accept, calls, loops);
                walk(reject, calls, loops);
            }
            S::Switch { cases, .. } => {
                for c in cases {
                    walk(&c.body, calls, loops);
                }
            }
            S::Loop {
                body, continuing, ..
            } => {
                *loops += 1;
                walk(body, calls, loops);
                walk(continuing, calls, loops);
            }
            S::Call { function, .. } => calls.push(*function),
            _ => {}
        }
    }
}

fn function_counts(module: &naga::Module, f: &naga::Function, depth: usize) -> StaticCounts {
    use naga::Expression as E;
    let mut c = StaticCounts::default();
    for (_, e) in f.expressions.iter() {
        match e {
            E::ImageSample { .. } | E::ImageLoad { .. } => c.texture_fetches += 1,
            E::Binary { .. }
            | E::Unary { .. }
            | E::Math { .. }
            | E::Select { .. }
            | E::Relational { .. }
            | E::As { .. } => c.alu_ops += 1,
            _ => {}
        }
    }
    let mut calls = Vec::new();
    walk(&f.body, &mut calls, &mut c.loops);
    // WGSL forbids recursion; the depth bound only guards against a malformed module.
    if depth < 64 {
        for h in calls {
            c = c + function_counts(module, &module.functions[h], depth + 1);
        }
    }
    c
}

/// The static counts of the function `probe_lookup` in `src` (WGSL).
pub fn static_counts(src: &str, entry: &str) -> Result<StaticCounts> {
    let module = naga::front::wgsl::parse_str(src)
        .map_err(|e| failed(entry, "WGSL parse", e.emit_to_string(src)))?;
    let f = module
        .functions
        .iter()
        .find(|(_, f)| f.name.as_deref() == Some("probe_lookup"))
        .map(|(_, f)| f)
        .ok_or_else(|| failed(entry, "static counts", "no fn probe_lookup".into()))?;
    Ok(function_counts(&module, f, 0))
}
