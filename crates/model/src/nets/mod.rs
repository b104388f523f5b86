//! The Siamese embedding network (paper Sec. III-A, IV-B): a backbone, the head of
//! [`head`], unit-norm 32-D output. One file per building block.

pub mod head;
pub mod inception;
pub mod small;
pub mod spatial_softmax;

use crate::config::{Backbone, ModelConfig};
use crate::error::{ModelError, Result};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;
use tch::{Device, Kind, Tensor, nn, nn::ModuleT};

/// Everything that fixes the network's shape and its input: written to `model.toml`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NetSpec {
    /// `small` or `inception-v3`.
    pub backbone: Backbone,
    /// Input width.
    pub input_width: u32,
    /// Input height.
    pub input_height: u32,
    /// Output dimension.
    pub embedding_dim: i64,
    /// Depth of the head's convolutions.
    pub head_channels: i64,
    /// Width of the head's fully connected layer.
    pub head_fc: i64,
    /// The small backbone's block channels (unused for Inception).
    pub small_channels: [i64; 5],
    /// Per-channel mean subtracted from RGB in `[0, 1]`.
    pub mean: [f64; 3],
    /// Per-channel standard deviation it is divided by.
    pub std: [f64; 3],
}

impl NetSpec {
    /// The network a model configuration asks for, with its backbone's normalisation:
    /// ImageNet mean/std for `small`, `[-1, 1]` for Inception (torchvision's
    /// `transform_input` for its ImageNet weights).
    pub fn from_config(m: &ModelConfig) -> Self {
        let (mean, std) = match m.backbone {
            Backbone::Small => ([0.485, 0.456, 0.406], [0.229, 0.224, 0.225]),
            Backbone::InceptionV3 => ([0.5; 3], [0.5; 3]),
        };
        Self {
            backbone: m.backbone,
            input_width: m.size.width,
            input_height: m.size.height,
            embedding_dim: m.embedding_dim,
            head_channels: m.head_channels,
            head_fc: m.head_fc,
            small_channels: m.small_channels,
            mean,
            std,
        }
    }

    /// The backbone's feature map (height, width) for this input, if it is not empty.
    pub fn feature_size(&self) -> Option<(i64, i64)> {
        let (h, w) = (self.input_height as i64, self.input_width as i64);
        let conv = |x: i64, k: i64, s: i64, p: i64| (x + 2 * p - k).div_euclid(s) + 1;
        let f = |x: i64| -> i64 {
            match self.backbone {
                Backbone::Small => small::STRIDES.iter().fold(x, |x, &s| conv(x, 3, s, 1)),
                Backbone::InceptionV3 => {
                    let x = conv(conv(x, 3, 2, 0), 3, 1, 0); // 1a, 2a (2b keeps the size)
                    let x = conv(x, 3, 2, 0); // max pool
                    let x = conv(x, 3, 1, 0); // 4a (3b is 1x1)
                    conv(x, 3, 2, 0) // max pool; Mixed_5b-d keep the size
                }
            }
        };
        let (fh, fw) = (f(h), f(w));
        (fh >= 1 && fw >= 1).then_some((fh, fw))
    }

    fn check(&self) -> Result<()> {
        if self.feature_size().is_none() {
            return Err(ModelError::Config {
                file: "model".into(),
                detail: format!(
                    "input {}x{} is too small for the {} backbone",
                    self.input_width,
                    self.input_height,
                    self.backbone.name()
                ),
            });
        }
        Ok(())
    }
}

#[derive(Debug)]
enum BackboneNet {
    Small(small::SmallCnn),
    Inception(inception::InceptionTrunk),
}

/// The embedding network with its own variables.
#[derive(Debug)]
pub struct EmbeddingNet {
    /// All variables: `backbone.*` and `head.*`.
    pub vs: nn::VarStore,
    backbone: BackboneNet,
    head: head::Head,
    /// Its shape and input.
    pub spec: NetSpec,
}

/// A batch of rgb8 images, `(N, H, W, 3)` `u8`, from raw bytes.
pub fn images_from_rgb8(bytes: &[u8], n: usize, width: u32, height: u32) -> Result<Tensor> {
    let want = n * width as usize * height as usize * 3;
    if bytes.len() != want {
        return Err(ModelError::Input {
            what: "rgb8 image bytes".into(),
            expected: format!("{want} ({n} x {width}x{height}x3)"),
            got: bytes.len().to_string(),
        });
    }
    Ok(Tensor::f_from_slice(bytes)?.f_view([n as i64, height as i64, width as i64, 3])?)
}

impl EmbeddingNet {
    /// A freshly initialised network on `device` (initialisation follows `tch::manual_seed`).
    pub fn new(spec: &NetSpec, device: Device) -> Result<Self> {
        spec.check()?;
        let vs = nn::VarStore::new(device);
        let root = vs.root();
        let (backbone, c) = match spec.backbone {
            Backbone::Small => {
                let b = small::SmallCnn::new(&(&root / "backbone"), spec.small_channels);
                let c = b.out_channels;
                (BackboneNet::Small(b), c)
            }
            Backbone::InceptionV3 => (
                BackboneNet::Inception(inception::InceptionTrunk::new(&(&root / "backbone"))),
                inception::OUT_CHANNELS,
            ),
        };
        let head = head::Head::new(
            &(&root / "head"),
            c,
            spec.head_channels,
            spec.head_fc,
            spec.embedding_dim,
        );
        Ok(Self {
            vs,
            backbone,
            head,
            spec: spec.clone(),
        })
    }

    /// The device the variables live on.
    pub fn device(&self) -> Device {
        self.vs.device()
    }

    fn check_input(&self, x: &Tensor, kind: Kind, what: &str) -> Result<(i64, i64, i64, i64)> {
        let s = &self.spec;
        let size = x.size();
        let expected = match kind {
            Kind::Uint8 => format!("(N, {}, {}, 3) u8", s.input_height, s.input_width),
            _ => format!("(N, 3, {}, {}) f32", s.input_height, s.input_width),
        };
        let ok_shape = size.len() == 4
            && match kind {
                Kind::Uint8 => {
                    size[1] == s.input_height as i64
                        && size[2] == s.input_width as i64
                        && size[3] == 3
                }
                _ => {
                    size[1] == 3
                        && size[2] == s.input_height as i64
                        && size[3] == s.input_width as i64
                }
            };
        if !ok_shape || x.kind() != kind || size[0] < 1 {
            return Err(ModelError::Input {
                what: what.into(),
                expected,
                got: format!("{size:?} {:?}", x.kind()),
            });
        }
        Ok((size[0], size[1], size[2], size[3]))
    }

    /// rgb8 `(N, H, W, 3)` to the normalised float input `(N, 3, H, W)` on the model's device.
    pub fn preprocess(&self, images: &Tensor) -> Result<Tensor> {
        let x = self.to_unit(images)?;
        self.normalise(&x)
    }

    /// rgb8 `(N, H, W, 3)` to float `(N, 3, H, W)` in `[0, 1]` on the model's device
    /// (what augmentation works on).
    pub fn to_unit(&self, images: &Tensor) -> Result<Tensor> {
        self.check_input(images, Kind::Uint8, "images")?;
        Ok(images
            .f_to_device(self.device())?
            .f_permute([0, 3, 1, 2])?
            .f_to_kind(Kind::Float)?
            .f_div_scalar(255.0)?)
    }

    /// `[0, 1]` float `(N, 3, H, W)` to the network's input: `(x - mean) / std` per channel.
    pub fn normalise(&self, x: &Tensor) -> Result<Tensor> {
        let stat = |v: &[f64; 3]| -> Result<Tensor> {
            Ok(Tensor::f_from_slice(v)?
                .f_to_kind(Kind::Float)?
                .f_view([1, 3, 1, 1])?
                .f_to_device(self.device())?)
        };
        Ok(x.f_sub(&stat(&self.spec.mean)?)?
            .f_div(&stat(&self.spec.std)?)?)
    }

    /// Normalised float input `(N, 3, H, W)` to unit-norm embeddings `(N, D)`.
    pub fn forward_t(&self, x: &Tensor, train: bool) -> Result<Tensor> {
        self.check_input(x, Kind::Float, "input tensor")?;
        let f = self.features_t(x, train);
        Ok(self.head.forward(&f, train)?)
    }

    /// The backbone's feature map (the "Images" baseline's features, before any metric learning).
    pub fn features_t(&self, x: &Tensor, train: bool) -> Tensor {
        match &self.backbone {
            BackboneNet::Small(b) => b.forward_t(x, train),
            BackboneNet::Inception(b) => b.forward_t(x, train),
        }
    }

    /// Embeds rgb8 images `(N, H, W, 3)` in evaluation mode, without gradients.
    pub fn embed_images(&self, images: &Tensor) -> Result<Tensor> {
        let x = self.preprocess(images)?;
        tch::no_grad(|| self.forward_t(&x, false))
    }

    /// The variables by name, sorted.
    pub fn named_tensors(&self) -> BTreeMap<String, Tensor> {
        self.vs.variables().into_iter().collect()
    }

    /// Writes every variable to a safetensors file, in name order.
    pub fn save(&self, path: &Path) -> Result<()> {
        save_vars(&self.vs, path)
    }

    /// Loads every variable from a safetensors file written by [`save`](Self::save):
    /// the names and shapes must be exactly the model's, or the error names the tensor.
    pub fn load(&mut self, path: &Path) -> Result<()> {
        let file = read_safetensors(path)?;
        let ours = self.named_tensors();
        copy_checked(&ours, &file, "", path, true)
    }

    /// Loads backbone weights by torchvision parameter name (`Conv2d_1a_3x3.conv.weight`
    /// for `inception-v3`, `block0.conv.weight` for `small`). Every backbone tensor must be
    /// in the file with its shape; tensors of the rest of the source network (Mixed_6a on,
    /// `fc`, `AuxLogits`) and `num_batches_tracked` are ignored.
    pub fn load_backbone(&mut self, path: &Path) -> Result<usize> {
        let file = read_safetensors(path)?;
        let ours: BTreeMap<String, Tensor> = self
            .named_tensors()
            .into_iter()
            .filter(|(k, _)| k.starts_with("backbone."))
            .collect();
        copy_checked(&ours, &file, "backbone.", path, false)?;
        Ok(ours.len())
    }
}

/// Writes every variable of `vs` to a safetensors file, in name order.
pub fn save_vars(vs: &nn::VarStore, path: &Path) -> Result<()> {
    let named: Vec<(String, Tensor)> = vs
        .variables()
        .into_iter()
        .collect::<BTreeMap<_, _>>()
        .into_iter()
        .collect();
    Tensor::write_safetensors(&named, path).map_err(|e| ModelError::Checkpoint {
        path: path.display().to_string(),
        detail: e.to_string(),
    })
}

/// Reads a safetensors file; errors name it.
pub fn read_safetensors(path: &Path) -> Result<BTreeMap<String, Tensor>> {
    if !path.is_file() {
        return Err(ModelError::Checkpoint {
            path: path.display().to_string(),
            detail: "no such file".into(),
        });
    }
    let v = Tensor::read_safetensors(path).map_err(|e| ModelError::Checkpoint {
        path: path.display().to_string(),
        detail: format!("not a readable safetensors file: {e}"),
    })?;
    Ok(v.into_iter().collect())
}

/// Copies `file[name minus prefix]` into every tensor of `ours`, checking names and
/// shapes; with `exact`, tensors of the file that the model lacks are an error too.
pub(crate) fn copy_checked(
    ours: &BTreeMap<String, Tensor>,
    file: &BTreeMap<String, Tensor>,
    prefix: &str,
    path: &Path,
    exact: bool,
) -> Result<()> {
    let fname = path.display().to_string();
    for (name, var) in ours {
        let key = name.strip_prefix(prefix).unwrap_or(name);
        let Some(src) = file.get(key) else {
            return Err(ModelError::MissingTensor {
                file: fname,
                name: key.into(),
                expected: var.size(),
            });
        };
        if src.size() != var.size() {
            return Err(ModelError::TensorShape {
                file: fname,
                name: key.into(),
                expected: var.size(),
                got: src.size(),
            });
        }
    }
    if exact {
        let unknown: Vec<&String> = file
            .keys()
            .filter(|k| !ours.contains_key(&format!("{prefix}{k}")))
            .collect();
        if let Some(first) = unknown.first() {
            return Err(ModelError::UnexpectedTensor {
                file: fname,
                name: (*first).clone(),
                count: unknown.len(),
            });
        }
    }
    tch::no_grad(|| -> Result<()> {
        for (name, var) in ours {
            let key = name.strip_prefix(prefix).unwrap_or(name);
            if let Some(src) = file.get(key) {
                let src = src.f_to_kind(var.kind())?.f_to_device(var.device())?;
                var.shallow_clone().f_copy_(&src)?;
            }
        }
        Ok(())
    })
}
