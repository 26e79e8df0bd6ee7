//! The packed textures on a real GPU API (wgpu): the adapter, textures uploaded as the
//! files hold them, the shipped lookup shader's batch entry point run over queries, and
//! the timing of those passes. wgpu's types stay in here: every error is a
//! [`crate::Error`] naming what failed, never a panic.

use crate::error::{Error, Result};
use crate::pack::manifest::Manifest;
use crate::pack::Storage;
use crate::shader::{self, BrickShaderSpec, ShaderSpec};
use crate::texture::{Texture, TextureFormat, TextureShape};
use std::path::Path;
use std::sync::{Arc, Mutex};
use std::time::Instant;
use wgpu::util::DeviceExt;

/// Runs a future that wgpu's native backends complete without an executor.
fn block_on<F: std::future::Future>(f: F) -> F::Output {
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

fn gpu_err(what: impl std::fmt::Display) -> Error {
    Error::Unsupported(format!("GPU: {what}"))
}

/// A device with the features the packed volumes need (BC textures, also in 3D, and
/// filterable f32), on the first adapter that has them.
pub struct Gpu {
    device: wgpu::Device,
    queue: wgpu::Queue,
    name: String,
    software: bool,
    max_textures: u32,
    /// Errors outside an error scope (recorded, never a panic).
    uncaptured: Arc<Mutex<Vec<String>>>,
}

fn needed_features() -> wgpu::Features {
    wgpu::Features::TEXTURE_COMPRESSION_BC
        | wgpu::Features::TEXTURE_COMPRESSION_BC_SLICED_3D
        | wgpu::Features::FLOAT32_FILTERABLE
}

impl Gpu {
    /// The first adapter with the needed features, or an error saying why there is
    /// none (no Vulkan driver, no adapter, a missing feature).
    pub fn new() -> Result<Gpu> {
        let instance = wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle());
        let adapter = block_on(instance.request_adapter(&wgpu::RequestAdapterOptions::default()))
            .map_err(|e| gpu_err(format!("no adapter ({e})")))?;
        let info = adapter.get_info();
        let missing = needed_features() - adapter.features();
        if !missing.is_empty() {
            return Err(gpu_err(format!("adapter {} lacks {missing:?}", info.name)));
        }
        let limits = adapter.limits();
        let (device, queue) = block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("probepack"),
            required_features: needed_features(),
            required_limits: limits.clone(),
            ..Default::default()
        }))
        .map_err(|e| gpu_err(format!("adapter {}: no device ({e})", info.name)))?;
        let uncaptured = Arc::new(Mutex::new(Vec::new()));
        let sink = uncaptured.clone();
        device.on_uncaptured_error(Arc::new(move |e: wgpu::Error| {
            if let Ok(mut v) = sink.lock() {
                v.push(e.to_string());
            }
        }));
        Ok(Gpu {
            device,
            queue,
            name: format!("{} ({:?}, {:?})", info.name, info.backend, info.device_type),
            software: info.device_type == wgpu::DeviceType::Cpu,
            max_textures: limits.max_sampled_textures_per_shader_stage,
            uncaptured,
        })
    }

    /// Adapter name, backend and device type.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Whether the adapter is a software rasteriser (device type CPU: lavapipe,
    /// SwiftShader), where a pass of lookups costs CPU time, not GPU time.
    pub fn is_software(&self) -> bool {
        self.software
    }

    /// The adapter's `maxSampledTexturesPerShaderStage` (Vulkan:
    /// `maxPerStageDescriptorSampledImages`).
    pub fn max_textures_per_stage(&self) -> u32 {
        self.max_textures
    }

    /// The volume bind group of `pipeline`: the sampler and the uniform buffer, the
    /// `buffers` after them, then the texture `views` from binding `first` on.
    fn volume_group<'a>(
        &self,
        entry: &str,
        pipeline: &wgpu::ComputePipeline,
        (sampler, uniform): (&'a wgpu::Sampler, &'a wgpu::Buffer),
        buffers: Vec<wgpu::BindGroupEntry<'a>>,
        (views, first): (&'a [wgpu::TextureView], u32),
    ) -> Result<wgpu::BindGroup> {
        let mut entries = vec![
            wgpu::BindGroupEntry {
                binding: shader::SAMPLER_BINDING,
                resource: wgpu::BindingResource::Sampler(sampler),
            },
            wgpu::BindGroupEntry {
                binding: shader::UNIFORM_BINDING,
                resource: uniform.as_entire_binding(),
            },
        ];
        entries.extend(buffers);
        for (k, v) in views.iter().enumerate() {
            entries.push(wgpu::BindGroupEntry {
                binding: first + k as u32,
                resource: wgpu::BindingResource::TextureView(v),
            });
        }
        self.scoped(&format!("shader {entry}: bind group"), || {
            self.device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: None,
                layout: &pipeline.get_bind_group_layout(shader::VOLUME_GROUP),
                entries: &entries,
            })
        })
    }

    /// Runs `f` in a validation error scope: its wgpu errors become an error naming
    /// `what`.
    fn scoped<T>(&self, what: &str, f: impl FnOnce() -> T) -> Result<T> {
        let scope = self.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let v = f();
        match block_on(scope.pop()) {
            None => Ok(v),
            Some(e) => Err(gpu_err(format!("{what}: {e}"))),
        }
    }

    fn check_textures(&self, entry: &str, n: usize) -> Result<()> {
        if n > self.max_textures as usize {
            return Err(gpu_err(format!(
                "shader {entry} binds {n} textures; adapter {} allows {} per shader stage (maxSampledTexturesPerShaderStage)",
                self.name, self.max_textures
            )));
        }
        Ok(())
    }
}

/// The wgpu format of a probe texture format.
fn wgpu_format(f: TextureFormat) -> Result<wgpu::TextureFormat> {
    Ok(match f {
        TextureFormat::Bc6hUf16 => wgpu::TextureFormat::Bc6hRgbUfloat,
        TextureFormat::Bc6hSf16 => wgpu::TextureFormat::Bc6hRgbFloat,
        TextureFormat::Bc1Unorm => wgpu::TextureFormat::Bc1RgbaUnorm,
        TextureFormat::Rgba16Float => wgpu::TextureFormat::Rgba16Float,
        TextureFormat::Rgba32Float => wgpu::TextureFormat::Rgba32Float,
        TextureFormat::Rg11b10Float => wgpu::TextureFormat::Rg11b10Ufloat,
        TextureFormat::Rgb9e5Float => wgpu::TextureFormat::Rgb9e5Ufloat,
        other => return Err(gpu_err(format!("no probe textures in {other:?}"))),
    })
}

/// Uploads `tex` (its blocks as they are) into a 3D texture of `size` texels.
fn upload(gpu: &Gpu, tex: &Texture, size: [u32; 3]) -> Result<wgpu::Texture> {
    let format = wgpu_format(tex.format)?;
    let (bw, bh) = tex.format.block_dims();
    let extent = wgpu::Extent3d {
        width: size[0],
        height: size[1],
        depth_or_array_layers: size[2],
    };
    gpu.scoped("texture upload", || {
        let t = gpu.device.create_texture(&wgpu::TextureDescriptor {
            label: None,
            size: extent,
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D3,
            format,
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
    })
}

/// A volume bound for its shader: the pipeline of `probe_lookup_batch` and the volume
/// bind group (group 0 of `formats/shaders.md`).
pub struct Bound {
    entry: String,
    pipeline: wgpu::ComputePipeline,
    volume: wgpu::BindGroup,
}

impl Bound {
    /// The shader entry (the manifest's `shader` field).
    pub fn entry(&self) -> &str {
        &self.entry
    }
}

/// The compute pipeline of `probe_lookup_batch` in `src`.
fn compile(gpu: &Gpu, label: &str, src: String) -> Result<wgpu::ComputePipeline> {
    gpu.scoped(&format!("shader {label}"), || {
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
                entry_point: Some(shader::BATCH_ENTRY),
                compilation_options: Default::default(),
                cache: None,
            })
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

fn le_bytes<T: Copy, const N: usize>(v: &[T], f: impl Fn(T) -> [u8; N]) -> Vec<u8> {
    v.iter().flat_map(|&x| f(x)).collect()
}

impl Gpu {
    /// Binds a per-volume layout held in memory: `textures[k]` is texture k of
    /// `spec` (`None` for one left out as constant: a 1×1×1 zero texture is bound),
    /// each created at [`shader::allocated_size`] of [`ShaderSpec::texture_dims`] of
    /// `dims` (the probes) in `storage`; `uniform` is
    /// the `ProbeVolume` block ([`shader::uniform_block`]).
    pub fn bind_volume(
        &self,
        spec: &ShaderSpec,
        storage: Storage,
        dims: [u32; 3],
        uniform: &[f32],
        textures: &[Option<&Texture>],
    ) -> Result<Bound> {
        let entry = spec.entry();
        self.check_textures(&entry, spec.textures().len())?;
        if textures.len() != spec.textures().len() {
            return Err(gpu_err(format!(
                "shader {entry}: {} textures given, the layout has {}",
                textures.len(),
                spec.textures().len()
            )));
        }
        let pipeline = compile(self, &entry, spec.wgsl())?;
        let alloc = shader::allocated_size(storage, spec.texture_dims(dims));
        let zero = Texture::from_f32(
            TextureFormat::Rgba32Float,
            1,
            1,
            TextureShape::Volume { depth: 1 },
            &[0.0; 4],
        )?;
        let mut uploaded = Vec::new();
        for t in textures {
            uploaded.push(match t {
                Some(t) => upload(self, t, alloc)?,
                None => upload(self, &zero, [1, 1, 1])?,
            });
        }
        let views: Vec<wgpu::TextureView> = uploaded
            .iter()
            .map(|t| t.create_view(&Default::default()))
            .collect();
        let sampler = linear_sampler(self);
        let ubuf = buffer(
            self,
            &le_bytes(uniform, f32::to_le_bytes),
            wgpu::BufferUsages::UNIFORM,
        );
        let volume = self.volume_group(
            &entry,
            &pipeline,
            (&sampler, &ubuf),
            Vec::new(),
            (&views, shader::TEXTURE_BINDING0),
        )?;
        Ok(Bound {
            entry,
            pipeline,
            volume,
        })
    }

    /// Loads the per-volume pack of `manifest_path`: every written file uploaded as it
    /// is, constants bound as a 1×1×1 zero texture, the uniform block from the manifest.
    pub fn bind_manifest(&self, manifest_path: &Path) -> Result<(Bound, ShaderSpec, Manifest)> {
        let m = Manifest::read(manifest_path)?;
        let spec = ShaderSpec::from_manifest(&m, manifest_path)?;
        let storage = Storage::from_name(&m.storage)?;
        let dir = manifest_path.parent().unwrap_or(Path::new("."));
        let files = m
            .textures
            .iter()
            .map(|t| {
                t.file
                    .as_ref()
                    .map(|f| crate::container::read_texture(&dir.join(f)))
                    .transpose()
            })
            .collect::<Result<Vec<_>>>()?;
        let refs: Vec<Option<&Texture>> = files.iter().map(Option::as_ref).collect();
        let uniform = shader::uniform_values(&m)?;
        let b = self.bind_volume(&spec, storage, m.dims, &uniform, &refs)?;
        Ok((b, spec, m))
    }

    /// Loads the per-brick pack of `manifest_path`: every atlas uploaded as written, the
    /// brick table and constants as storage buffers, the uniform block. An error naming
    /// the limit when the shader binds more textures than the adapter allows per stage.
    pub fn bind_bricks(&self, manifest_path: &Path) -> Result<(Bound, BrickShaderSpec, Manifest)> {
        let m = Manifest::read(manifest_path)?;
        let spec = BrickShaderSpec::from_manifest(&m, manifest_path)?;
        let entry = spec.entry();
        self.check_textures(&entry, spec.texture_count())?;
        let pipeline = compile(self, &entry, spec.wgsl())?;
        let b = m
            .bricks
            .as_ref()
            .ok_or_else(|| Error::input(manifest_path, "bricks", "a per-brick volume", "none"))?;
        let dir = manifest_path.parent().unwrap_or(Path::new("."));
        let mut uploaded = Vec::new();
        for (gi, g) in b.groups.iter().enumerate() {
            for (k, t) in g.textures.iter().enumerate() {
                let f = t.file.as_ref().ok_or_else(|| {
                    Error::input(
                        manifest_path,
                        format!("bricks.groups[{gi}].textures[{k}].file"),
                        "a file name",
                        "null",
                    )
                })?;
                let tex = crate::container::read_texture(&dir.join(f))?;
                // S is a multiple of 4: atlases are whole blocks, created at their size.
                uploaded.push(upload(self, &tex, t.size)?);
            }
        }
        let views: Vec<wgpu::TextureView> = uploaded
            .iter()
            .map(|t| t.create_view(&Default::default()))
            .collect();
        let sampler = linear_sampler(self);
        let words = shader::brick_uniform_words(&m, &spec)?;
        let ubuf = buffer(
            self,
            &le_bytes(&words, u32::to_le_bytes),
            wgpu::BufferUsages::UNIFORM,
        );
        let (table, constants) = shader::brick_table(&m, &spec)?;
        let tbuf = buffer(
            self,
            &le_bytes(&table, u32::to_le_bytes),
            wgpu::BufferUsages::STORAGE,
        );
        let cbuf = buffer(
            self,
            &le_bytes(&constants, f32::to_le_bytes),
            wgpu::BufferUsages::STORAGE,
        );
        let mut buffers = vec![wgpu::BindGroupEntry {
            binding: shader::BRICK_TABLE_BINDING,
            resource: tbuf.as_entire_binding(),
        }];
        if !spec.constants().is_empty() {
            buffers.push(wgpu::BindGroupEntry {
                binding: shader::BRICK_CONSTANTS_BINDING,
                resource: cbuf.as_entire_binding(),
            });
        }
        let volume = self.volume_group(
            &entry,
            &pipeline,
            (&sampler, &ubuf),
            buffers,
            (&views, shader::BRICK_TEXTURE_BINDING0),
        )?;
        Ok((
            Bound {
                entry,
                pipeline,
                volume,
            },
            spec,
            m,
        ))
    }
}

/// The buffers of one batch of queries for one bound volume, reusable across passes.
pub struct Batch {
    n: usize,
    group: wgpu::BindGroup,
    results: wgpu::Buffer,
    readback: wgpu::Buffer,
}

impl Batch {
    /// Queries in the batch.
    pub fn len(&self) -> usize {
        self.n
    }

    /// Whether the batch has no queries.
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }
}

impl Gpu {
    /// Prepares `queries` (world position, normal; at least one) for `b`'s pipeline.
    pub fn batch(&self, b: &Bound, queries: &[([f32; 3], [f32; 3])]) -> Result<Batch> {
        if queries.is_empty() {
            return Err(gpu_err("a batch of no queries"));
        }
        let mut q = Vec::with_capacity(queries.len() * 8);
        for (p, n) in queries {
            q.extend_from_slice(&[p[0], p[1], p[2], 0.0, n[0], n[1], n[2], 0.0]);
        }
        let size = (queries.len() * 16) as u64;
        self.scoped("query buffers", || {
            let qbuf = buffer(
                self,
                &le_bytes(&q, f32::to_le_bytes),
                wgpu::BufferUsages::STORAGE,
            );
            let results = self.device.create_buffer(&wgpu::BufferDescriptor {
                label: None,
                size,
                usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
                mapped_at_creation: false,
            });
            let readback = self.device.create_buffer(&wgpu::BufferDescriptor {
                label: None,
                size,
                usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            });
            let cbuf = buffer(
                self,
                &le_bytes(&[queries.len() as u32, 0, 0, 0], u32::to_le_bytes),
                wgpu::BufferUsages::UNIFORM,
            );
            let group = self.device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: None,
                layout: &b.pipeline.get_bind_group_layout(shader::BATCH_GROUP),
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
        })
    }

    /// Runs one compute pass of the batch and waits for the GPU to finish (`copy`: and
    /// copies the results for reading back).
    pub fn dispatch(&self, b: &Bound, batch: &Batch, copy: bool) -> Result<()> {
        self.scoped(&format!("shader {}: dispatch", b.entry), || {
            let mut enc = self.device.create_command_encoder(&Default::default());
            {
                let mut pass = enc.begin_compute_pass(&Default::default());
                pass.set_pipeline(&b.pipeline);
                pass.set_bind_group(shader::VOLUME_GROUP, &b.volume, &[]);
                pass.set_bind_group(shader::BATCH_GROUP, &batch.group, &[]);
                pass.dispatch_workgroups((batch.n as u32).div_ceil(shader::BATCH_WORKGROUP), 1, 1);
            }
            if copy {
                enc.copy_buffer_to_buffer(
                    &batch.results,
                    0,
                    &batch.readback,
                    0,
                    (batch.n * 16) as u64,
                );
            }
            self.queue.submit([enc.finish()]);
        })?;
        self.device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| gpu_err(format!("shader {}: wait: {e}", b.entry)))?;
        if let Some(e) = self.uncaptured.lock().ok().and_then(|mut v| v.pop()) {
            return Err(gpu_err(format!("shader {}: {e}", b.entry)));
        }
        Ok(())
    }

    /// Runs the batch and reads the RGB results back, one per query.
    pub fn run(&self, b: &Bound, batch: &Batch) -> Result<Vec<[f32; 3]>> {
        self.dispatch(b, batch, true)?;
        let slice = batch.readback.slice(..);
        let status = Arc::new(Mutex::new(None));
        let s2 = status.clone();
        slice.map_async(wgpu::MapMode::Read, move |r| {
            if let Ok(mut s) = s2.lock() {
                *s = Some(r);
            }
        });
        self.device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| gpu_err(format!("shader {}: read back: {e}", b.entry)))?;
        match status.lock().ok().and_then(|mut s| s.take()) {
            Some(Ok(())) => {}
            other => return Err(gpu_err(format!("shader {}: read back: {other:?}", b.entry))),
        }
        let out = {
            let data = slice
                .get_mapped_range()
                .map_err(|e| gpu_err(format!("shader {}: read back: {e}", b.entry)))?;
            data.chunks_exact(16)
                .map(|c| {
                    let f = |i: usize| {
                        f32::from_le_bytes([c[4 * i], c[4 * i + 1], c[4 * i + 2], c[4 * i + 3]])
                    };
                    [f(0), f(1), f(2)]
                })
                .collect()
        };
        batch.readback.unmap();
        Ok(out)
    }

    /// Times compute passes of `passes` (each a bound volume and its batch): one
    /// warm-up pass each (the driver compiles each pipeline's variant on first use),
    /// then `rounds` rounds with the passes interleaved. Per pass, the seconds of each
    /// round (submission to completion, wall clock).
    pub fn time_passes(&self, passes: &[(&Bound, &Batch)], rounds: usize) -> Result<Vec<Vec<f64>>> {
        for (b, batch) in passes {
            self.dispatch(b, batch, false)?;
        }
        let mut times = vec![Vec::with_capacity(rounds); passes.len()];
        for _ in 0..rounds {
            for (i, (b, batch)) in passes.iter().enumerate() {
                let t = Instant::now();
                self.dispatch(b, batch, false)?;
                times[i].push(t.elapsed().as_secs_f64());
            }
        }
        Ok(times)
    }
}
