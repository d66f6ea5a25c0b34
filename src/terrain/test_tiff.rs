//! Tests only: small single-band Float32 GeoTIFFs written with the `tiff` crate's encoder,
//! carrying the tags GDAL writes (pixel scale and tiepoint or a transformation, GeoKeys,
//! `GDAL_NODATA`, `GDAL_METADATA`), so each reader rule is tested on a real file.

use tiff::encoder::{colortype::Gray32Float, TiffEncoder};
use tiff::tags::Tag;

/// The georeferencing and metadata tags of a test GeoTIFF; `None` leaves a tag out.
#[derive(Debug, Clone, Default)]
pub struct Tags {
    pub pixel_scale: Option<[f64; 3]>,
    pub tiepoint: Option<[f64; 6]>,
    pub transformation: Option<[f64; 16]>,
    /// `(key, value)` inline SHORT GeoKeys.
    pub geokeys: Vec<(u16, u16)>,
    pub nodata: Option<String>,
    pub gdal_metadata: Option<String>,
    /// Rows per strip (the default: the whole image in one strip).
    pub rows_per_strip: Option<u32>,
}

impl Tags {
    /// A north-up raster of `pixel`-sized square pixels whose north-west corner is `(x, y)`.
    pub fn north_up(x: f64, y: f64, pixel: f64, geokeys: &[(u16, u16)]) -> Tags {
        Tags {
            pixel_scale: Some([pixel, pixel, 0.0]),
            tiepoint: Some([0.0, 0.0, 0.0, x, y, 0.0]),
            geokeys: geokeys.to_vec(),
            ..Tags::default()
        }
    }
}

/// The bytes of a `cols` x `rows` Float32 GeoTIFF holding `z` (row-major, the file's first
/// row first) with `tags`.
pub fn geotiff(cols: u32, rows: u32, z: &[f32], tags: &Tags) -> Vec<u8> {
    let mut out = std::io::Cursor::new(Vec::new());
    let mut enc = TiffEncoder::new(&mut out).unwrap();
    let mut img = enc.new_image::<Gray32Float>(cols, rows).unwrap();
    if let Some(n) = tags.rows_per_strip {
        img.rows_per_strip(n).unwrap();
    }
    let e = img.encoder();
    if let Some(s) = tags.pixel_scale {
        e.write_tag(Tag::ModelPixelScaleTag, &s[..]).unwrap();
    }
    if let Some(t) = tags.tiepoint {
        e.write_tag(Tag::ModelTiepointTag, &t[..]).unwrap();
    }
    if let Some(m) = tags.transformation {
        e.write_tag(Tag::Unknown(34264), &m[..]).unwrap();
    }
    if !tags.geokeys.is_empty() {
        let mut dir = vec![1u16, 1, 0, tags.geokeys.len() as u16];
        for &(k, v) in &tags.geokeys {
            dir.extend([k, 0, 1, v]);
        }
        e.write_tag(Tag::GeoKeyDirectoryTag, &dir[..]).unwrap();
    }
    if let Some(n) = &tags.nodata {
        e.write_tag(Tag::GdalNodata, n.as_str()).unwrap();
    }
    if let Some(m) = &tags.gdal_metadata {
        e.write_tag(Tag::Unknown(42112), m.as_str()).unwrap();
    }
    img.write_data(z).unwrap();
    out.into_inner()
}

/// [`geotiff`] written to `name` in `dir`; its path.
pub fn write(
    dir: &std::path::Path,
    name: &str,
    cols: u32,
    rows: u32,
    z: &[f32],
    tags: &Tags,
) -> std::path::PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, geotiff(cols, rows, z, tags)).unwrap();
    p
}
