//! A packed volume on a real GPU API (wgpu): the adapter, the written files uploaded as
//! 3D textures, and the shipped lookup shader's batch entry point run over queries.
//! Shared by `tests/gpu.rs` and `examples/gpu_lookup_time.rs`.

#![allow(dead_code)]

use probepack::pack::manifest::Manifest;
use probepack::pack::Storage;
use probepack::shader::{self, ShaderSpec};
use probepack::texture::{Texture, TextureFormat};
use std::path::Path;
use wgpu::util::DeviceExt;

/// Runs a future that wgpu's native backends complete without an executor.
pub fn block_on<F: std::future::Future>(f: F) -> F::Output {
    let mut f = std::pin::pin!(f);
    let waker = std::task::Waker::noop();
    let mut cx = std::task::Context::from_waker(waker);
    loop {
        if let std::task::Poll::Ready(v) = f.as_mut().poll(&mut cx) {
            return v;
        }
        std::thread::yield_now();
    }
}

/// A device with the features the packed volumes need.
pub struct Gpu {
    pub device: wgpu::Device,
    pub queue: wgpu::Queue,
    /// Adapter name and backend, for the logs.
    pub name: String,
}

/// Features every packed storage needs: BC textures (also in 3D) and filterable f32.
pub fn needed_features() -> wgpu::Features {
    wgpu::Features::TEXTURE_COMPRESSION_BC
        | wgpu::Features::TEXTURE_COMPRESSION_BC_SLICED_3D
        | wgpu::Features::FLOAT32_FILTERABLE
}

/// The first adapter with [`needed_features`], or why there is none.
pub fn gpu() -> Result<Gpu, String> {
    let instance = wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle());
    let adapter = block_on(instance.request_adapter(&wgpu::RequestAdapterOptions::default()))
        .map_err(|e| format!("no adapter: {e}"))?;
    let info = adapter.get_info();
    let missing = needed_features() - adapter.features();
    if !missing.is_empty() {
        return Err(format!("adapter {} lacks {missing:?}", info.name));
    }
    let (device, queue) = block_on(adapter.request_device(&wgpu::DeviceDescriptor {
        label: Some("probepack"),
        required_features: needed_features(),
        required_limits: adapter.limits(),
        ..Default::default()
    }))
    .map_err(|e| format!("adapter {}: no device: {e}", info.name))?;
    Ok(Gpu {
        device,
        queue,
        name: format!("{} ({:?}, {:?})", info.name, info.backend, info.device_type),
    })
}

fn wgpu_format(f: TextureFormat) -> wgpu::TextureFormat {
    match f {
        TextureFormat::Bc6hUf16 => wgpu::TextureFormat::Bc6hRgbUfloat,
        TextureFormat::Bc6hSf16 => wgpu::TextureFormat::Bc6hRgbFloat,
        TextureFormat::Bc1Unorm => wgpu::TextureFormat::Bc1RgbaUnorm,
        TextureFormat::Rgba16Float => wgpu::TextureFormat::Rgba16Float,
        TextureFormat::Rgba32Float => wgpu::TextureFormat::Rgba32Float,
        TextureFormat::Rg11b10Float => wgpu::TextureFormat::Rg11b10Ufloat,
        TextureFormat::Rgb9e5Float => wgpu::TextureFormat::Rgb9e5Ufloat,
        other => panic!("no probe textures in {other:?}"),
    }
}

/// Uploads `tex` (as the file holds it) into a 3D texture of `size` texels.
fn upload(gpu: &Gpu, tex: &Texture, size: [u32; 3]) -> wgpu::Texture {
    let (bw, bh) = tex.format.block_dims();
    let extent = wgpu::Extent3d {
        width: size[0],
        height: size[1],
        depth_or_array_layers: size[2],
    };
    let t = gpu.device.create_texture(&wgpu::TextureDescriptor {
        label: None,
        size: extent,
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D3,
        format: wgpu_format(tex.format),
        usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
        view_formats: &[],
        texture_binding_view_dimension: None,
    });
    gpu.queue.write_texture(
        wgpu::TexelCopyTextureInfo {
            texture: &t,
            mip_level: 0,
            origin: wgpu::Origin3d::ZERO,
            aspect: wgpu::TextureAspect::All,
        },
        &tex.data,
        wgpu::TexelCopyBufferLayout {
            offset: 0,
            bytes_per_row: Some(tex.width.div_ceil(bw) * tex.format.bytes_per_block()),
            rows_per_image: Some(tex.height.div_ceil(bh)),
        },
        extent,
    );
    t
}

/// A volume bound for the shipped shader: the pipeline of `probe_lookup_batch` and its
/// volume bind group.
pub struct Bound {
    pub spec: ShaderSpec,
    pub manifest: Manifest,
    pub pipeline: wgpu::ComputePipeline,
    pub volume: wgpu::BindGroup,
    /// The decoded raw texels (before the value map) of each texture, `None` for a
    /// constant one: what the CPU emulation filters.
    pub raw: Vec<Option<Vec<[f32; 3]>>>,
}

/// Loads the packed volume of `manifest_path` onto `gpu`: every written file uploaded as
/// it is, constants bound as a 1×1×1 zero texture, the uniform block from the manifest.
pub fn bind(gpu: &Gpu, manifest_path: &Path) -> Bound {
    let m = Manifest::read(manifest_path).unwrap();
    let spec = ShaderSpec::from_manifest(&m, manifest_path).unwrap();
    // The shipped text must be what naga validates.
    spec.source(shader::Lang::Wgsl).unwrap();
    let pipeline = compile(gpu, &spec.entry(), spec.wgsl());
    let storage = Storage::from_name(&m.storage).unwrap();
    let alloc = shader::allocated_size(storage, m.dims);
    let dir = manifest_path.parent().unwrap();
    let zero = Texture::from_f32(
        TextureFormat::Rgba32Float,
        1,
        1,
        probepack::texture::TextureShape::Volume { depth: 1 },
        &[0.0; 4],
    )
    .unwrap();
    let mut textures = Vec::new();
    let mut raw = Vec::new();
    for t in &m.textures {
        match &t.file {
            Some(f) => {
                let tex = probepack::container::read_texture(&dir.join(f)).unwrap();
                raw.push(Some(
                    probepack::pack::decode_texture(
                        &tex,
                        &probepack::bc1::RangeMap::identity(probepack::bc1::Transfer::Linear),
                    )
                    .unwrap(),
                ));
                textures.push(upload(gpu, &tex, alloc));
            }
            None => {
                raw.push(None);
                textures.push(upload(gpu, &zero, [1, 1, 1]));
            }
        }
    }
    let views: Vec<wgpu::TextureView> = textures
        .iter()
        .map(|t| t.create_view(&Default::default()))
        .collect();
    let sampler = linear_sampler(gpu);
    let uniform: Vec<u8> = shader::uniform_values(&m)
        .unwrap()
        .iter()
        .flat_map(|v| v.to_le_bytes())
        .collect();
    let ubuf = buffer(gpu, &uniform, wgpu::BufferUsages::UNIFORM);
    let mut entries = vec![
        wgpu::BindGroupEntry {
            binding: shader::SAMPLER_BINDING,
            resource: wgpu::BindingResource::Sampler(&sampler),
        },
        wgpu::BindGroupEntry {
            binding: shader::UNIFORM_BINDING,
            resource: ubuf.as_entire_binding(),
        },
    ];
    for (k, v) in views.iter().enumerate() {
        entries.push(wgpu::BindGroupEntry {
            binding: shader::TEXTURE_BINDING0 + k as u32,
            resource: wgpu::BindingResource::TextureView(v),
        });
    }
    let volume = gpu.device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: None,
        layout: &pipeline.get_bind_group_layout(shader::VOLUME_GROUP),
        entries: &entries,
    });
    Bound {
        spec,
        manifest: m,
        pipeline,
        volume,
        raw,
    }
}

impl Pipelined for Bound {
    fn pipeline(&self) -> &wgpu::ComputePipeline {
        &self.pipeline
    }
    fn volume(&self) -> &wgpu::BindGroup {
        &self.volume
    }
}

/// A bound volume: the batch pipeline and its volume bind group.
pub trait Pipelined {
    fn pipeline(&self) -> &wgpu::ComputePipeline;
    fn volume(&self) -> &wgpu::BindGroup;
}

/// The compute pipeline of `probe_lookup_batch` in `src`.
fn compile(gpu: &Gpu, label: &str, src: String) -> wgpu::ComputePipeline {
    let module = gpu
        .device
        .create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some(label),
            source: wgpu::ShaderSource::Wgsl(src.into()),
        });
    gpu.device
        .create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some(label),
            layout: None,
            module: &module,
            entry_point: Some("probe_lookup_batch"),
            compilation_options: Default::default(),
            cache: None,
        })
}

/// Linear min/mag filtering, clamp to edge (`formats/shaders.md`).
fn linear_sampler(gpu: &Gpu) -> wgpu::Sampler {
    gpu.device.create_sampler(&wgpu::SamplerDescriptor {
        address_mode_u: wgpu::AddressMode::ClampToEdge,
        address_mode_v: wgpu::AddressMode::ClampToEdge,
        address_mode_w: wgpu::AddressMode::ClampToEdge,
        mag_filter: wgpu::FilterMode::Linear,
        min_filter: wgpu::FilterMode::Linear,
        ..Default::default()
    })
}

fn buffer(gpu: &Gpu, bytes: &[u8], usage: wgpu::BufferUsages) -> wgpu::Buffer {
    gpu.device
        .create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: None,
            contents: bytes,
            usage,
        })
}

/// A per-brick volume bound for its shader.
pub struct BrickBound {
    pub spec: shader::BrickShaderSpec,
    pub manifest: Manifest,
    pub pipeline: wgpu::ComputePipeline,
    pub volume: wgpu::BindGroup,
    /// Per group, the decoded raw texels (before the value map) of each atlas texture.
    pub raw: Vec<Vec<Vec<[f32; 3]>>>,
}

impl Pipelined for BrickBound {
    fn pipeline(&self) -> &wgpu::ComputePipeline {
        &self.pipeline
    }
    fn volume(&self) -> &wgpu::BindGroup {
        &self.volume
    }
}

/// Loads the per-brick volume of `manifest_path` onto `gpu`: every atlas uploaded as
/// written, the brick table and constants as storage buffers, the uniform block.
pub fn bind_bricks(gpu: &Gpu, manifest_path: &Path) -> BrickBound {
    let m = Manifest::read(manifest_path).unwrap();
    let spec = shader::BrickShaderSpec::from_manifest(&m, manifest_path).unwrap();
    assert_eq!(m.shader.as_deref(), Some(spec.entry().as_str()));
    spec.source(shader::Lang::Wgsl).unwrap();
    let limit = gpu.device.limits().max_sampled_textures_per_shader_stage as usize;
    assert!(
        spec.texture_count() <= limit,
        "{}: {} textures, the adapter binds {limit} per stage",
        spec.entry(),
        spec.texture_count()
    );
    let pipeline = compile(gpu, &spec.entry(), spec.wgsl());
    let b = m.bricks.as_ref().unwrap();
    let dir = manifest_path.parent().unwrap();
    let mut textures = Vec::new();
    let mut raw = Vec::new();
    for g in &b.groups {
        let mut r = Vec::new();
        for t in &g.textures {
            let tex =
                probepack::container::read_texture(&dir.join(t.file.as_ref().unwrap())).unwrap();
            r.push(
                probepack::pack::decode_texture(
                    &tex,
                    &probepack::bc1::RangeMap::identity(probepack::bc1::Transfer::Linear),
                )
                .unwrap(),
            );
            // S is a multiple of 4: atlases are whole blocks, created at their size.
            textures.push(upload(gpu, &tex, t.size));
        }
        raw.push(r);
    }
    let views: Vec<wgpu::TextureView> = textures
        .iter()
        .map(|t| t.create_view(&Default::default()))
        .collect();
    let sampler = linear_sampler(gpu);
    let words = shader::brick_uniform_words(&m, &spec).unwrap();
    let ubuf = buffer(
        gpu,
        &words
            .iter()
            .flat_map(|v| v.to_le_bytes())
            .collect::<Vec<u8>>(),
        wgpu::BufferUsages::UNIFORM,
    );
    let (table, constants) = shader::brick_table(&m, &spec).unwrap();
    let tbuf = buffer(
        gpu,
        &table
            .iter()
            .flat_map(|v| v.to_le_bytes())
            .collect::<Vec<u8>>(),
        wgpu::BufferUsages::STORAGE,
    );
    let cbuf = buffer(
        gpu,
        &constants
            .iter()
            .flat_map(|v| v.to_le_bytes())
            .collect::<Vec<u8>>(),
        wgpu::BufferUsages::STORAGE,
    );
    let mut entries = vec![
        wgpu::BindGroupEntry {
            binding: shader::SAMPLER_BINDING,
            resource: wgpu::BindingResource::Sampler(&sampler),
        },
        wgpu::BindGroupEntry {
            binding: shader::UNIFORM_BINDING,
            resource: ubuf.as_entire_binding(),
        },
        wgpu::BindGroupEntry {
            binding: shader::BRICK_TABLE_BINDING,
            resource: tbuf.as_entire_binding(),
        },
    ];
    if !spec.constants().is_empty() {
        entries.push(wgpu::BindGroupEntry {
            binding: shader::BRICK_CONSTANTS_BINDING,
            resource: cbuf.as_entire_binding(),
        });
    }
    for (k, v) in views.iter().enumerate() {
        entries.push(wgpu::BindGroupEntry {
            binding: shader::BRICK_TEXTURE_BINDING0 + k as u32,
            resource: wgpu::BindingResource::TextureView(v),
        });
    }
    let volume = gpu.device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: None,
        layout: &pipeline.get_bind_group_layout(shader::VOLUME_GROUP),
        entries: &entries,
    });
    BrickBound {
        spec,
        manifest: m,
        pipeline,
        volume,
        raw,
    }
}

/// Buffers of one batch of queries, reusable across dispatches.
pub struct Batch {
    pub n: usize,
    group: wgpu::BindGroup,
    results: wgpu::Buffer,
    readback: wgpu::Buffer,
}

/// Prepares `queries` (position, normal) for `b`'s pipeline.
pub fn batch(gpu: &Gpu, b: &impl Pipelined, queries: &[([f32; 3], [f32; 3])]) -> Batch {
    let mut q = Vec::with_capacity(queries.len() * 8);
    for (p, n) in queries {
        q.extend_from_slice(&[p[0], p[1], p[2], 0.0, n[0], n[1], n[2], 0.0]);
    }
    let bytes: Vec<u8> = q.iter().flat_map(|v| v.to_le_bytes()).collect();
    let qbuf = gpu
        .device
        .create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: None,
            contents: &bytes,
            usage: wgpu::BufferUsages::STORAGE,
        });
    let size = (queries.len() * 16) as u64;
    let results = gpu.device.create_buffer(&wgpu::BufferDescriptor {
        label: None,
        size,
        usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
        mapped_at_creation: false,
    });
    let readback = gpu.device.create_buffer(&wgpu::BufferDescriptor {
        label: None,
        size,
        usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    let count: Vec<u8> = [queries.len() as u32, 0, 0, 0]
        .iter()
        .flat_map(|v| v.to_le_bytes())
        .collect();
    let cbuf = gpu
        .device
        .create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: None,
            contents: &count,
            usage: wgpu::BufferUsages::UNIFORM,
        });
    let group = gpu.device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: None,
        layout: &b.pipeline().get_bind_group_layout(shader::BATCH_GROUP),
        entries: &[
            wgpu::BindGroupEntry {
                binding: 0,
                resource: qbuf.as_entire_binding(),
            },
            wgpu::BindGroupEntry {
                binding: 1,
                resource: results.as_entire_binding(),
            },
            wgpu::BindGroupEntry {
                binding: 2,
                resource: cbuf.as_entire_binding(),
            },
        ],
    });
    Batch {
        n: queries.len(),
        group,
        results,
        readback,
    }
}

/// Runs the batch and waits for the GPU (no read back).
pub fn dispatch(gpu: &Gpu, b: &impl Pipelined, batch: &Batch, copy: bool) {
    let mut enc = gpu.device.create_command_encoder(&Default::default());
    {
        let mut pass = enc.begin_compute_pass(&Default::default());
        pass.set_pipeline(b.pipeline());
        pass.set_bind_group(shader::VOLUME_GROUP, b.volume(), &[]);
        pass.set_bind_group(shader::BATCH_GROUP, &batch.group, &[]);
        pass.dispatch_workgroups((batch.n as u32).div_ceil(shader::BATCH_WORKGROUP), 1, 1);
    }
    if copy {
        enc.copy_buffer_to_buffer(&batch.results, 0, &batch.readback, 0, (batch.n * 16) as u64);
    }
    gpu.queue.submit([enc.finish()]);
    gpu.device
        .poll(wgpu::PollType::wait_indefinitely())
        .unwrap();
}

/// Runs the batch and reads the results back.
pub fn run(gpu: &Gpu, b: &impl Pipelined, batch: &Batch) -> Vec<[f32; 3]> {
    dispatch(gpu, b, batch, true);
    let slice = batch.readback.slice(..);
    slice.map_async(wgpu::MapMode::Read, |r| r.unwrap());
    gpu.device
        .poll(wgpu::PollType::wait_indefinitely())
        .unwrap();
    let out = {
        let data = slice.get_mapped_range().unwrap();
        data.chunks_exact(16)
            .map(|c| {
                let f = |i: usize| f32::from_le_bytes(c[4 * i..4 * i + 4].try_into().unwrap());
                [f(0), f(1), f(2)]
            })
            .collect()
    };
    batch.readback.unmap();
    out
}
