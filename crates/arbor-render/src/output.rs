//! The rendered image and how it is written: the format follows the file's extension, and
//! the file appears whole or not at all.

use std::path::{Path, PathBuf};

use glam::Vec3;

/// A rendered image in linear radiance.
#[derive(Clone, Debug, PartialEq)]
pub struct Image {
    pub width: u32,
    pub height: u32,
    pub pixels: Vec<Vec3>,
}

/// How linear radiance becomes the 8 bits of a PNG, JPEG or BMP pixel (clamped to [0, 1]
/// first). A float format (`.hdr`) keeps the radiance as it is.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Encoding {
    /// The sRGB transfer curve, what a display expects of an image file.
    #[default]
    Srgb,
    /// The values as they are: what the reference tracer writes, so its scene's colours match.
    Linear,
}

impl Encoding {
    pub const ALL: [Encoding; 2] = [Encoding::Srgb, Encoding::Linear];

    pub fn name(self) -> &'static str {
        match self {
            Encoding::Srgb => "srgb",
            Encoding::Linear => "linear",
        }
    }

    /// The 8-bit value of a radiance component.
    fn encode(self, x: f32) -> u8 {
        // A NaN stays NaN through the curve and becomes 0 in the saturating cast.
        let x = x.clamp(0.0, 1.0);
        let s = match self {
            Encoding::Linear => x,
            Encoding::Srgb if x <= 0.003_130_8 => 12.92 * x,
            Encoding::Srgb => 1.055 * x.powf(1.0 / 2.4) - 0.055,
        };
        (s * 255.0 + 0.5) as u8
    }
}

arbor_bvh::named_enum!(Encoding, "encoding");

/// The image file formats `render` writes, by extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    Png,
    Jpeg,
    Bmp,
    /// Radiance HDR (RGBE): linear floats, unclamped.
    Hdr,
}

impl Format {
    /// The extensions known, for messages.
    pub const EXTENSIONS: &'static str = ".png, .jpg, .jpeg, .bmp, .hdr";

    /// The format a file name asks for, or an error that lists the known ones.
    pub fn of(path: &Path) -> Result<Format, String> {
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase);
        match ext.as_deref() {
            Some("png") => Ok(Format::Png),
            Some("jpg" | "jpeg") => Ok(Format::Jpeg),
            Some("bmp") => Ok(Format::Bmp),
            Some("hdr") => Ok(Format::Hdr),
            _ => Err(format!(
                "{}: unknown image type; give the file one of {}",
                path.display(),
                Self::EXTENSIONS
            )),
        }
    }
}

/// JPEG quality of `render`'s output: high, since a render has fine detail and hard edges.
const JPEG_QUALITY: u8 = 92;

impl Image {
    /// 8-bit sRGB, clamped.
    pub fn to_rgb8(&self) -> image::RgbImage {
        self.to_rgb8_as(Encoding::Srgb)
    }

    /// 8 bits a component by `encoding`, clamped.
    pub fn to_rgb8_as(&self, encoding: Encoding) -> image::RgbImage {
        image::RgbImage::from_fn(self.width, self.height, |x, y| {
            let p = self.pixels[(y * self.width + x) as usize];
            image::Rgb(p.to_array().map(|c| encoding.encode(c)))
        })
    }

    pub fn save_png(&self, path: &Path) -> Result<(), image::ImageError> {
        self.to_rgb8()
            .save_with_format(path, image::ImageFormat::Png)
    }

    /// Write the image in the format its extension names ([`Format::of`]), 8-bit formats by
    /// `encoding`. It is written to a temporary file beside `path` and renamed, so `path` is
    /// either the whole image or what it was before.
    pub fn save(&self, path: &Path, encoding: Encoding) -> Result<(), String> {
        let format = Format::of(path)?;
        let name = path
            .file_name()
            .ok_or_else(|| format!("{}: not a file name", path.display()))?;
        let mut temp_name = std::ffi::OsString::from(".");
        temp_name.push(name);
        temp_name.push(format!(".{}.partial", std::process::id()));
        let temp: PathBuf = path.with_file_name(temp_name);
        let written = self
            .write(&temp, format, encoding)
            .and_then(|()| std::fs::rename(&temp, path).map_err(|e| e.to_string()));
        if written.is_err() {
            let _ = std::fs::remove_file(&temp);
        }
        written.map_err(|e| format!("cannot write {}: {e}", path.display()))
    }

    fn write(&self, path: &Path, format: Format, encoding: Encoding) -> Result<(), String> {
        let file = std::fs::File::create(path).map_err(|e| e.to_string())?;
        let mut out = std::io::BufWriter::new(file);
        let result = match format {
            Format::Png => self
                .to_rgb8_as(encoding)
                .write_to(&mut out, image::ImageFormat::Png),
            Format::Bmp => self
                .to_rgb8_as(encoding)
                .write_to(&mut out, image::ImageFormat::Bmp),
            Format::Jpeg => {
                let rgb = self.to_rgb8_as(encoding);
                image::codecs::jpeg::JpegEncoder::new_with_quality(&mut out, JPEG_QUALITY)
                    .encode_image(&rgb)
            }
            Format::Hdr => {
                let floats: Vec<image::Rgb<f32>> = self
                    .pixels
                    .iter()
                    .map(|p| {
                        image::Rgb(
                            p.to_array()
                                .map(|c| if c.is_finite() { c.max(0.0) } else { 0.0 }),
                        )
                    })
                    .collect();
                image::codecs::hdr::HdrEncoder::new(&mut out).encode(
                    &floats,
                    self.width as usize,
                    self.height as usize,
                )
            }
        };
        result.map_err(|e| e.to_string())?;
        use std::io::Write;
        out.flush().map_err(|e| e.to_string())?;
        out.get_ref().sync_all().map_err(|e| e.to_string())
    }
}

/// Write `frames` as an animated GIF that loops, `fps` frames a second, each 8-bit by
/// `encoding` and reduced to the GIF's 256 colours by the encoder's quantiser.
pub fn save_gif(frames: &[Image], fps: f32, encoding: Encoding, path: &Path) -> Result<(), String> {
    use image::codecs::gif::{GifEncoder, Repeat};
    let fail = |e: &dyn std::fmt::Display| format!("cannot write {}: {e}", path.display());
    let file = std::fs::File::create(path).map_err(|e| fail(&e))?;
    let mut gif = GifEncoder::new_with_speed(std::io::BufWriter::new(file), 10);
    gif.set_repeat(Repeat::Infinite).map_err(|e| fail(&e))?;
    // GIF delays are in hundredths of a second.
    let delay = image::Delay::from_numer_denom_ms((100_000.0 / fps).round() as u32, 100);
    for f in frames {
        let rgba = image::DynamicImage::ImageRgb8(f.to_rgb8_as(encoding)).to_rgba8();
        gif.encode_frame(image::Frame::from_parts(rgba, 0, 0, delay))
            .map_err(|e| fail(&e))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn encodings() {
        assert_eq!(Encoding::Linear.encode(0.5), 128);
        assert_eq!(Encoding::Srgb.encode(0.5), 188);
        assert_eq!(Encoding::Srgb.encode(f32::NAN), 0);
        assert_eq!(Encoding::Linear.encode(7.0), 255);
        assert_eq!("linear".parse::<Encoding>(), Ok(Encoding::Linear));
        assert!("gamma".parse::<Encoding>().unwrap_err().contains("srgb"));
    }

    #[test]
    fn formats_by_extension() {
        assert_eq!(Format::of(Path::new("a.PNG")), Ok(Format::Png));
        assert_eq!(Format::of(Path::new("a.jpeg")), Ok(Format::Jpeg));
        assert_eq!(Format::of(Path::new("dir/a.bmp")), Ok(Format::Bmp));
        assert_eq!(Format::of(Path::new("a.hdr")), Ok(Format::Hdr));
        let e = Format::of(Path::new("a.tiff")).unwrap_err();
        assert!(e.contains("a.tiff") && e.contains(".bmp"), "{e}");
        assert!(Format::of(Path::new("noext")).is_err());
    }

    #[test]
    fn every_format_reads_back() {
        let tmp = tempfile::Builder::new()
            .prefix("arbor-output-")
            .tempdir()
            .unwrap();
        let dir = tmp.path();
        let img = Image {
            width: 3,
            height: 2,
            pixels: (0..6)
                .map(|i| Vec3::new(i as f32 / 5.0, 0.25, 2.0))
                .collect(),
        };
        for (name, format) in [
            ("a.png", image::ImageFormat::Png),
            ("a.jpg", image::ImageFormat::Jpeg),
            ("a.bmp", image::ImageFormat::Bmp),
            ("a.hdr", image::ImageFormat::Hdr),
        ] {
            let path = dir.join(name);
            img.save(&path, Encoding::Linear).unwrap();
            let bytes = std::fs::read(&path).unwrap();
            assert_eq!(image::guess_format(&bytes).unwrap(), format, "{name}");
            let back = image::load_from_memory(&bytes).unwrap();
            assert_eq!((back.width(), back.height()), (3, 2), "{name}");
            if format == image::ImageFormat::Bmp || format == image::ImageFormat::Png {
                // Lossless: the linear encoding of 0.25 is 64.
                assert_eq!(back.to_rgb8().get_pixel(0, 0).0, [0, 64, 255], "{name}");
            }
            if format == image::ImageFormat::Hdr {
                // Unclamped radiance survives (RGBE keeps about 1 % precision).
                let v = back.to_rgb32f().get_pixel(2, 1).0;
                assert!((v[2] - 2.0).abs() < 0.02, "{v:?}");
            }
        }
        // No temporary file is left behind, and a failed write leaves nothing.
        let names: Vec<_> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names.len(), 4, "{names:?}");
        let e = img
            .save(&dir.join("missing-dir/a.png"), Encoding::Srgb)
            .unwrap_err();
        assert!(e.contains("missing-dir/a.png"), "{e}");
    }

    #[test]
    fn an_animation_is_written_as_a_looping_gif_of_its_frames() {
        let frame = |c: f32| Image {
            width: 4,
            height: 3,
            pixels: vec![Vec3::splat(c); 12],
        };
        let dir = std::env::temp_dir().join(format!("arbor-gif-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("a.gif");
        save_gif(&[frame(0.1), frame(0.9)], 12.0, Encoding::Srgb, &path).unwrap();
        let bytes = std::fs::read(&path).unwrap();
        assert_eq!(&bytes[..6], b"GIF89a");
        let decoder = image::codecs::gif::GifDecoder::new(std::io::Cursor::new(bytes)).unwrap();
        let frames = image::AnimationDecoder::into_frames(decoder)
            .collect_frames()
            .unwrap();
        assert_eq!(frames.len(), 2);
        assert_eq!(frames[0].buffer().dimensions(), (4, 3));
        std::fs::remove_dir_all(&dir).unwrap();
        // A directory that does not exist is an error that names the file.
        let e = save_gif(
            &[frame(0.5)],
            12.0,
            Encoding::Srgb,
            &dir.join("no/such.gif"),
        );
        assert!(e.unwrap_err().contains("such.gif"));
    }
}
