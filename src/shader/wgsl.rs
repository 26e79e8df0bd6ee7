//! WGSL text of a lookup shader, generated from the packed layout and the encoding's
//! weight functions (the same definitions as `crate::basis` and `crate::lookup`,
//! constants computed here from `crate::ico`, never pasted).

use super::{ShaderSpec, BATCH_GROUP, BATCH_WORKGROUP, SAMPLER_BINDING, TEXTURE_BINDING0};
use super::{UNIFORM_BINDING, VOLUME_GROUP};
use crate::basis::{Basis, Kind};
use crate::bc1::Transfer;
use crate::ico;
use std::fmt::Write;

/// An f32 literal (shortest round-trip form; always has a `.` or an exponent).
pub(super) fn lit(x: f64) -> String {
    let v = x as f32;
    let s = format!("{v:?}");
    if s.contains('.') || s.contains('e') {
        s
    } else {
        format!("{s}.0")
    }
}

pub(super) fn vec3_lit(v: [f64; 3]) -> String {
    format!("vec3<f32>({}, {}, {})", lit(v[0]), lit(v[1]), lit(v[2]))
}

/// A WGSL identifier for a basis (`sh3` → `sh3`, `ad-rbf` → `ad_rbf`, `sg12:4` → `sg12_4`).
pub(super) fn ident(b: &Basis) -> String {
    b.name()
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
        .collect::<String>()
        .replace("__", "_")
}

/// Icosahedron tables (vertex triples, dual rows, Bézier edge constants) and the face
/// lookup, shared by the face-based weight functions. Tables indexed at run time are
/// `var<private>`, not `const`: naga's SPIR-V output copies a `const` array into a local
/// one at every run-time-indexed access.
fn ico_tables(out: &mut String, bezier: bool) {
    let g = ico::geometry();
    let phi = ico::PHI;
    let _ = writeln!(
        out,
        "// Icosahedron faces (spec order): vertex triples and dual rows N_i (b_i = d·N_i)."
    );
    let _ = writeln!(
        out,
        "var<private> ICO_FACE_V: array<vec3<u32>, 20> = array<vec3<u32>, 20>("
    );
    for f in ico::FACES {
        let _ = writeln!(out, "    vec3<u32>({}u, {}u, {}u),", f[0], f[1], f[2]);
    }
    let _ = writeln!(out, ");");
    let _ = writeln!(
        out,
        "var<private> ICO_FACE_N: array<mat3x3<f32>, 20> = array<mat3x3<f32>, 20>("
    );
    for n in &g.dual {
        let _ = writeln!(
            out,
            "    mat3x3<f32>({}, {}, {}),",
            vec3_lit(n[0]),
            vec3_lit(n[1]),
            vec3_lit(n[2])
        );
    }
    let _ = writeln!(out, ");");
    if bezier {
        // Per face and local vertex a: 2/(3√5)·[u_p·t̂_a, u_p·ŝ_a, u_o·t̂_a, u_o·ŝ_a],
        // u the unit tangent at a towards the neighbour p = a+1, o = a+2 (mod 3).
        let k = 2.0 / (3.0 * 5f64.sqrt());
        let _ = writeln!(
            out,
            "// Bézier edge constants per face and local vertex (index 3·face + a)."
        );
        let _ = writeln!(
            out,
            "var<private> ICO_BEZIER_T: array<vec4<f32>, 60> = array<vec4<f32>, 60>("
        );
        for tri in ico::FACES {
            for a in 0..3 {
                let va = g.vertices[tri[a]];
                let mut t = [0.0; 4];
                for (e, b) in [(a + 1) % 3, (a + 2) % 3].into_iter().enumerate() {
                    let vb = g.vertices[tri[b]];
                    let u = ico::normalize(ico::sub(vb, ico::scale(va, ico::dot(va, vb))));
                    t[2 * e] = k * ico::dot(u, g.tangent[tri[a]]);
                    t[2 * e + 1] = k * ico::dot(u, g.bitangent[tri[a]]);
                }
                let _ = writeln!(
                    out,
                    "    vec4<f32>({}, {}, {}, {}),",
                    lit(t[0]),
                    lit(t[1]),
                    lit(t[2]),
                    lit(t[3])
                );
            }
        }
        let _ = writeln!(out, ");");
    }
    let _ = writeln!(
        out,
        r#"
// The face containing d: the octant's base face, or the face straddling a coordinate
// plane across the first failing edge plane (the spec's constant-time test).
fn ico_face(d: vec3<f32>) -> u32 {{
    let a = abs(d);
    let ta = a.x + {p2} * a.y - {p} * a.z;
    let tb = -{p} * a.x + a.y + {p2} * a.z;
    let tc = {p2} * a.x - {p} * a.y + a.z;
    let bx = select(0u, 1u, d.x < 0.0);
    let by = select(0u, 1u, d.y < 0.0);
    let bz = select(0u, 1u, d.z < 0.0);
    var f = bx + 2u * by + 4u * bz;
    f = select(f, 16u + bx + 2u * by, tc < 0.0);
    f = select(f, 12u + bx + 2u * bz, tb < 0.0);
    f = select(f, 8u + by + 2u * bz, ta < 0.0);
    return f;
}}

// Clamped spherical barycentrics of d in face f.
fn ico_bary(d: vec3<f32>, f: u32) -> vec3<f32> {{
    return max(d * ICO_FACE_N[f], vec3<f32>(0.0));
}}"#,
        p = lit(phi),
        p2 = lit(phi * phi)
    );
}

/// The dense weight function `weights_<ident>(d) -> array<f32, n>` of basis `b`.
fn weight_fn(out: &mut String, b: &Basis) {
    let n = b.len();
    let name = ident(b);
    let _ = writeln!(out);
    match b.kind() {
        Kind::Sh(o) if *o <= 3 => {
            let pi = std::f64::consts::PI;
            let k0 = 0.5 / pi.sqrt();
            let k1 = (3.0 / (4.0 * pi)).sqrt();
            let k2 = (15.0 / (4.0 * pi)).sqrt();
            let k20 = (5.0 / (16.0 * pi)).sqrt();
            let k22 = (15.0 / (16.0 * pi)).sqrt();
            let mut terms = vec![lit(k0)];
            if *o >= 2 {
                terms.push(format!("{} * d.y", lit(-k1)));
                terms.push(format!("{} * d.z", lit(k1)));
                terms.push(format!("{} * d.x", lit(-k1)));
            }
            if *o >= 3 {
                terms.push(format!("{} * d.x * d.y", lit(k2)));
                terms.push(format!("{} * d.y * d.z", lit(-k2)));
                terms.push(format!("{} * (3.0 * d.z * d.z - 1.0)", lit(k20)));
                terms.push(format!("{} * d.x * d.z", lit(-k2)));
                terms.push(format!("{} * (d.x * d.x - d.y * d.y)", lit(k22)));
            }
            let _ = writeln!(
                out,
                "// Real SH, orthonormal, Condon–Shortley phase, index l² + l + m.\nfn weights_{name}(d: vec3<f32>) -> array<f32, {n}> {{\n    return array<f32, {n}>(\n        {},\n    );\n}}",
                terms.join(",\n        ")
            );
        }
        Kind::Sh(o) => {
            // The fully normalised associated-Legendre recurrence of `crate::sh::eval`.
            let _ = writeln!(
                out,
                r#"// Real SH of order {o}, orthonormal, Condon–Shortley phase, index l² + l + m: the
// normalised associated-Legendre recurrence (every intermediate is O(1)).
fn weights_{name}(d: vec3<f32>) -> array<f32, {n}> {{
    var w: array<f32, {n}>;
    var nmm = {k0};
    var c = 1.0;
    var s = 0.0;
    for (var m = 0u; m < {o}u; m = m + 1u) {{
        if (m > 0u) {{
            nmm = -nmm * sqrt(f32(2u * m + 1u) / f32(2u * m));
            let c2 = c * d.x - s * d.y;
            s = c * d.y + s * d.x;
            c = c2;
        }}
        let sc = select({r2} * c, 1.0, m == 0u);
        let ss = {r2} * s;
        let mf = f32(m);
        w[m * m + 2u * m] = nmm * sc;
        if (m > 0u) {{
            w[m * m] = nmm * ss;
        }}
        if (m + 1u >= {o}u) {{
            continue;
        }}
        var n_prev = nmm;
        var n_cur = sqrt(2.0 * mf + 3.0) * d.z * nmm;
        let l1 = m + 1u;
        w[l1 * l1 + l1 + m] = n_cur * sc;
        if (m > 0u) {{
            w[l1 * l1 + l1 - m] = n_cur * ss;
        }}
        for (var l = m + 2u; l < {o}u; l = l + 1u) {{
            let lf = f32(l);
            let a = sqrt((4.0 * lf * lf - 1.0) / (lf * lf - mf * mf));
            let b = sqrt(((lf - 1.0) * (lf - 1.0) - mf * mf) / (4.0 * (lf - 1.0) * (lf - 1.0) - 1.0));
            let n_next = a * (d.z * n_cur - b * n_prev);
            w[l * l + l + m] = n_next * sc;
            if (m > 0u) {{
                w[l * l + l - m] = n_next * ss;
            }}
            n_prev = n_cur;
            n_cur = n_next;
        }}
    }}
    return w;
}}"#,
                k0 = lit(0.5 / std::f64::consts::PI.sqrt()),
                r2 = lit(std::f64::consts::SQRT_2),
            );
        }
        Kind::AmbientCube => {
            let _ = writeln!(
                out,
                r#"// Ambient Cube: max(0, ±d_axis)², order +x −x +y −y +z −z.
fn weights_{name}(d: vec3<f32>) -> array<f32, 6> {{
    let p = max(d, vec3<f32>(0.0));
    let q = max(-d, vec3<f32>(0.0));
    return array<f32, 6>(p.x * p.x, q.x * q.x, p.y * p.y, q.y * q.y, p.z * p.z, q.z * q.z);
}}"#
            );
        }
        Kind::Sg { axes, lambda } => {
            let _ = writeln!(
                out,
                "var<private> SG_AXES_{u}: array<vec3<f32>, {n}> = array<vec3<f32>, {n}>(",
                u = name.to_uppercase()
            );
            for a in axes {
                let _ = writeln!(out, "    {},", vec3_lit(*a));
            }
            let _ = writeln!(
                out,
                r#");
// Spherical Gaussians exp(λ(μ_i·d − 1)), λ = {lambda}.
fn weights_{name}(d: vec3<f32>) -> array<f32, {n}> {{
    var w: array<f32, {n}>;
    for (var i = 0u; i < {n}u; i = i + 1u) {{
        w[i] = exp({l} * (dot(SG_AXES_{u}[i], d) - 1.0));
    }}
    return w;
}}"#,
                l = lit(*lambda),
                u = name.to_uppercase()
            );
        }
        Kind::AdCos2 | Kind::AdRbf { .. } => {
            let (a, bb) = match b.kind() {
                Kind::AdRbf { alpha, beta, norm } => (alpha / norm, beta / norm),
                _ => (0.5, 0.0),
            };
            let g = ico::geometry();
            let _ = writeln!(
                out,
                "var<private> ICO_VERTS_{u}: array<vec3<f32>, 12> = array<vec3<f32>, 12>(",
                u = name.to_uppercase()
            );
            for v in &g.vertices {
                let _ = writeln!(out, "    {},", vec3_lit(*v));
            }
            let _ = writeln!(
                out,
                r#");
// Lobes c²(α + β c²), c = max(0, d·v̂_i), α = {a}, β = {bb}.
fn weights_{name}(d: vec3<f32>) -> array<f32, 12> {{
    var w: array<f32, 12>;
    for (var i = 0u; i < 12u; i = i + 1u) {{
        let c = max(dot(ICO_VERTS_{u}[i], d), 0.0);
        let c2 = c * c;
        w[i] = c2 * ({al} + {be} * c2);
    }}
    return w;
}}"#,
                al = lit(a),
                be = lit(bb),
                u = name.to_uppercase()
            );
        }
        Kind::AdLinear | Kind::AdLinearSbb => {
            let norm = if *b.kind() == Kind::AdLinear {
                "    let l = b / (b.x + b.y + b.z);"
            } else {
                "    let l = b;"
            };
            let _ = writeln!(
                out,
                r#"// Icosahedron linear: the face's {} barycentrics on its three vertices.
fn weights_{name}(d: vec3<f32>) -> array<f32, 12> {{
    var w: array<f32, 12>;
    let f = ico_face(d);
    let b = ico_bary(d, f);
{norm}
    let v = ICO_FACE_V[f];
    w[v.x] = l.x;
    w[v.y] = l.y;
    w[v.z] = l.z;
    return w;
}}"#,
                if *b.kind() == Kind::AdLinear {
                    "normalised (gnomonic)"
                } else {
                    "unnormalised spherical"
                }
            );
        }
        Kind::AdRgb => {
            let s5 = 5f64.sqrt();
            // Interior coefficients a0, a1, a2 (spec) × 6, folded into the corner and
            // edge weights as `crate::lookup` does.
            let a0 = 6.0 * (s5 - 5.0) / 40.0;
            let a1 = 6.0 * (11.0 * s5 - 15.0) / 40.0;
            let a2 = 6.0 * s5 / 10.0;
            let mut body = String::new();
            for a in 0..3 {
                let (p, o) = ((a + 1) % 3, (a + 2) % 3);
                let c = ["x", "y", "z"];
                let _ = writeln!(
                    body,
                    "    {{
        let sa = b.{ca} * b.{ca};
        let s3 = sa * 3.0;
        let cw = sa * b.{ca} + s0 * (q.{cp} + q.{co});
        let ep = s3 * b.{cp} + m1.{co} + m2.{cp};
        let eo = s3 * b.{co} + m1.{cp} + m2.{co};
        let t = ICO_BEZIER_T[3u * f + {a}u];
        let i = 3u * v.{ca};
        w[i] = cw + (ep + eo) * {r5};
        w[i + 1u] = ep * t.x + eo * t.z;
        w[i + 2u] = ep * t.y + eo * t.w;
    }}",
                    ca = c[a],
                    cp = c[p],
                    co = c[o],
                    r5 = lit(1.0 / s5)
                );
            }
            let _ = writeln!(
                out,
                r#"// Ambient Dice hybrid cubic Bézier: value, d/dt, d/ds per vertex (index 3·vertex + c),
// the face's three vertices non-zero.
fn weights_{name}(d: vec3<f32>) -> array<f32, 36> {{
    var w: array<f32, 36>;
    let f = ico_face(d);
    let b = ico_bary(d, f);
    let v = ICO_FACE_V[f];
    let q = vec3<f32>(b.y * b.z, b.x * b.z, b.x * b.y);
    let den = q.x + q.y + q.z;
    // The hybrid term vanishes at a vertex, where the denominator does too.
    let r = select(0.0, b.x * q.x / den, den > 0.0);
    let s0 = {a0} * r;
    let m1 = ({a1} * r) * q;
    let m2 = ({a2} * r) * q;
{body}    return w;
}}"#,
                a0 = lit(a0),
                a1 = lit(a1),
                a2 = lit(a2),
            );
        }
    }
}

/// The distinct bases of `enc`'s three channels (deduplicated by name, channel order).
pub(super) fn bases_of(enc: &crate::encoding::Encoding) -> Vec<&Basis> {
    let mut bases: Vec<&Basis> = Vec::new();
    for c in 0..3 {
        let b = enc.channel(c);
        if !bases.iter().any(|x| x.name() == b.name()) {
            bases.push(b);
        }
    }
    bases
}

/// The shared tables and one weight function per distinct basis of `encs`.
pub(super) fn weight_functions(out: &mut String, encs: &[&crate::encoding::Encoding]) {
    let mut bases: Vec<&Basis> = Vec::new();
    for e in encs {
        for b in bases_of(e) {
            if !bases.iter().any(|x| ident(x) == ident(b)) {
                bases.push(b);
            }
        }
    }
    let face_based = bases
        .iter()
        .any(|b| matches!(b.kind(), Kind::AdLinear | Kind::AdLinearSbb | Kind::AdRgb));
    let bezier = bases.iter().any(|b| *b.kind() == Kind::AdRgb);
    if face_based {
        let _ = writeln!(out);
        ico_tables(out, bezier);
    }
    for b in &bases {
        weight_fn(out, b);
    }
}

/// The value-map struct of one texture.
pub(super) const TEXMAP_STRUCT: &str = "struct TexMap {
    scale: vec4<f32>,
    bias: vec4<f32>,
}";

/// How one set of textures is read: the packed layout of `spec`, the WGSL names of its
/// textures and of their value maps, and the chroma expression (single-chroma).
pub(super) struct Fetch<'a> {
    pub spec: &'a ShaderSpec,
    /// WGSL name of texture k.
    pub texture: &'a dyn Fn(usize) -> String,
    /// WGSL expression of texture k's `TexMap`.
    pub map: &'a dyn Fn(usize) -> String,
    /// WGSL expression of the chroma (`vec4<f32>`, xyz used).
    pub chroma: String,
}

pub(super) const COMP: [&str; 3] = ["x", "y", "z"];

/// Statements evaluating `f`'s textures at the coordinate `uvw` in the normalised
/// direction `d`, ending with `return` of the RGB signal.
pub(super) fn fetch_and_return(out: &mut String, f: &Fetch) {
    let spec = f.spec;
    let enc = &spec.encoding;
    let bases = bases_of(enc);
    let wname = |c: usize| {
        let i = bases
            .iter()
            .position(|b| b.name() == enc.channel(c).name())
            .unwrap_or(0);
        format!("w{i}")
    };
    // Offset → (channel, coefficient) of the full layout.
    let mut inv = vec![(0usize, 0usize); enc.coeffs_per_probe()];
    for c in 0..3 {
        for i in 0..enc.channel(c).len() {
            inv[enc.offset(c, i)] = (c, i);
        }
    }
    for (i, b) in bases.iter().enumerate() {
        let _ = writeln!(out, "    let w{i} = weights_{}(d);", ident(b));
    }
    let _ = writeln!(out, "    var acc = vec3<f32>(0.0);");
    for (k, s) in spec.slots.iter().enumerate() {
        let _ = writeln!(
            out,
            "    let s{k} = textureSampleLevel({}, probe_sampler, uvw, 0.0).xyz;",
            (f.texture)(k)
        );
        let stored = if spec.transfer == Transfer::Sqrt {
            format!("s{k} * s{k}")
        } else {
            format!("s{k}")
        };
        let m = (f.map)(k);
        let _ = writeln!(
            out,
            "    let v{k} = {stored} * {m}.scale.xyz + {m}.bias.xyz;"
        );
        if spec.mono {
            for (ch, o) in s.channels.iter().enumerate() {
                if let Some(o) = o {
                    let _ = writeln!(out, "    acc.x = acc.x + w0[{o}] * v{k}.{};", COMP[ch]);
                }
            }
            continue;
        }
        let pairs: Vec<Option<(usize, usize)>> =
            s.channels.iter().map(|o| o.map(|o| inv[o])).collect();
        let vectorised = bases.len() == 1
            && pairs
                .iter()
                .enumerate()
                .all(|(ch, p)| matches!(p, Some((c, i)) if *c == ch && Some(*i) == pairs[0].map(|x| x.1)));
        if vectorised {
            let i = pairs[0].map_or(0, |x| x.1);
            let _ = writeln!(out, "    acc = acc + w0[{i}] * v{k};");
        } else {
            for (ch, p) in pairs.iter().enumerate() {
                if let Some((c, i)) = p {
                    let _ = writeln!(
                        out,
                        "    acc.{} = acc.{} + {}[{i}] * v{k}.{};",
                        COMP[*c],
                        COMP[*c],
                        wname(*c),
                        COMP[ch]
                    );
                }
            }
        }
    }
    super::normalised::scale_acc(out, spec);
    if spec.mono {
        let _ = writeln!(out, "    return acc.x * {}.xyz;", f.chroma);
    } else {
        to_rgb_return(out, enc);
    }
}

/// Statements evaluating the coefficient vector of `enc` (its full layout) stored at
/// `values[o + offset]` in the normalised direction `d`, ending with `return`.
pub(super) fn constant_and_return(out: &mut String, enc: &crate::encoding::Encoding, values: &str) {
    let bases = bases_of(enc);
    for (i, b) in bases.iter().enumerate() {
        let _ = writeln!(out, "    let w{i} = weights_{}(d);", ident(b));
    }
    let _ = writeln!(out, "    var acc = vec3<f32>(0.0);");
    for c in 0..3 {
        let wi = bases
            .iter()
            .position(|b| b.name() == enc.channel(c).name())
            .unwrap_or(0);
        for i in 0..enc.channel(c).len() {
            let _ = writeln!(
                out,
                "    acc.{cc} = acc.{cc} + w{wi}[{i}] * {values}[o + {}u];",
                enc.offset(c, i),
                cc = COMP[c]
            );
        }
    }
    to_rgb_return(out, enc);
}

/// `return` of the accumulated channels `acc` as RGB (the YCoCg → RGB matrix where the
/// encoding's channels are YCoCg).
pub(super) fn to_rgb_return(out: &mut String, enc: &crate::encoding::Encoding) {
    if !super::mixes(enc) {
        let _ = writeln!(out, "    return acc;");
        return;
    }
    let m = enc.space().to_rgb();
    let row = |r: usize| {
        let mut t = String::new();
        for c in 0..3 {
            let v = m[r][c];
            if v == 0.0 {
                continue;
            }
            let term = if v == 1.0 {
                format!("acc.{}", COMP[c])
            } else if v == -1.0 {
                format!("-acc.{}", COMP[c])
            } else {
                format!("{} * acc.{}", lit(v), COMP[c])
            };
            if t.is_empty() {
                t = term;
            } else if let Some(neg) = term.strip_prefix('-') {
                t = format!("{t} - {neg}");
            } else {
                t = format!("{t} + {term}");
            }
        }
        t
    };
    let _ = writeln!(
        out,
        "    // {:?} → RGB\n    return vec3<f32>({}, {}, {});",
        enc.space(),
        row(0),
        row(1),
        row(2)
    );
}

/// The batch compute entry point over `probe_lookup` (group [`BATCH_GROUP`]).
pub(super) fn batch_entry(out: &mut String) {
    let _ = writeln!(
        out,
        r#"
// Batch entry point: query i reads position queries[2i].xyz and normal queries[2i + 1].xyz
// and writes results[i].xyz; batch_count.x queries.
@group({BATCH_GROUP}) @binding(0) var<storage, read> queries: array<vec4<f32>>;
@group({BATCH_GROUP}) @binding(1) var<storage, read_write> results: array<vec4<f32>>;
@group({BATCH_GROUP}) @binding(2) var<uniform> batch_count: vec4<u32>;

@compute @workgroup_size({BATCH_WORKGROUP})
fn probe_lookup_batch(@builtin(global_invocation_id) id: vec3<u32>) {{
    let i = id.x;
    if (i >= batch_count.x) {{
        return;
    }}
    results[i] = vec4<f32>(probe_lookup(queries[2u * i].xyz, queries[2u * i + 1u].xyz), 0.0);
}}"#
    );
}

/// The WGSL source of `spec`.
pub(super) fn generate(spec: &ShaderSpec) -> String {
    let slots = &spec.slots;
    let nt = slots.len();
    let nmaps = super::normalised::map_count(spec);
    let mut out = String::new();
    let _ = writeln!(
        out,
        "// probepack lookup shader `{}`: {} textures, generated from the packed layout.\n// Bindings and addressing: formats/shaders.md.",
        spec.entry(),
        nt
    );
    let _ = writeln!(
        out,
        r#"
{TEXMAP_STRUCT}

struct ProbeVolume {{
    // xyz: world position of probe (0, 0, 0)
    origin: vec4<f32>,
    // xyz: 1 / probe spacing
    inv_spacing: vec4<f32>,
    // xyz: dims − 1 (the last logical texel)
    last_texel: vec4<f32>,
    // xyz: 1 / the size the textures were created at (BC: width, height rounded up to 4)
    inv_size: vec4<f32>,
    // xyz: the chroma of a single-chroma volume (rgb = scalar · chroma)
    chroma: vec4<f32>,
    // per texture: decoded = T⁻¹(filtered) · scale + bias (xyz)
    maps: array<TexMap, {nmaps}>,
}}

@group({VOLUME_GROUP}) @binding({SAMPLER_BINDING}) var probe_sampler: sampler;
@group({VOLUME_GROUP}) @binding({UNIFORM_BINDING}) var<uniform> probe_volume: ProbeVolume;"#
    );
    for (k, s) in slots.iter().enumerate() {
        let _ = writeln!(
            out,
            "@group({VOLUME_GROUP}) @binding({}) var t_{}: texture_3d<f32>;",
            TEXTURE_BINDING0 as usize + k,
            s.name
        );
    }
    super::normalised::binding(&mut out, spec);
    let _ = writeln!(
        out,
        r#"
// Texture coordinate of world position p: clamped to the logical texel centres, so the
// trilinear filter never reaches the padding of BC blocks.
fn probe_uvw(p: vec3<f32>) -> vec3<f32> {{
    let u = clamp((p - probe_volume.origin.xyz) * probe_volume.inv_spacing.xyz, vec3<f32>(0.0), probe_volume.last_texel.xyz);
    return (u + 0.5) * probe_volume.inv_size.xyz;
}}"#
    );
    weight_functions(&mut out, &[&spec.encoding]);
    let _ = writeln!(
        out,
        "\n// The RGB signal of the volume at world position `position` in direction `normal`.\nfn probe_lookup(position: vec3<f32>, normal: vec3<f32>) -> vec3<f32> {{\n    let uvw = probe_uvw(position);\n    let d = normalize(normal);"
    );
    super::normalised::fetch(&mut out, spec);
    let texture = |k: usize| format!("t_{}", slots[k].name);
    let map = |k: usize| format!("probe_volume.maps[{k}]");
    fetch_and_return(
        &mut out,
        &Fetch {
            spec,
            texture: &texture,
            map: &map,
            chroma: "probe_volume.chroma".into(),
        },
    );
    let _ = writeln!(out, "}}");
    batch_entry(&mut out);
    out
}
