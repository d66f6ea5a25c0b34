//! PURE: a georeferenced raster resampled onto the mission's local frame.
//!
//! The local frame (x north, y east, the local tangent plane at the mission's `[site]`) is
//! covered by a square lattice of nodes over the area plus the gradient stencil's margin. Each
//! node is converted local → WGS84 latitude/longitude (the site's inverse) → the raster's CRS
//! ([`Crs::from_wgs84`]), and its height is the raster's bilinear interpolation between
//! pixel centres **in the raster's own coordinates** ([`MapGrid::sample`]). Between nodes the
//! mission's [`Raster`] is bilinear again. The lattice spacing is half the raster's ground
//! resolution (its finer pixel side in metres at the site), so no detail of the DEM is lost
//! and the second interpolation adds about a quarter of the DEM's own bilinear error, unless
//! that would take more than [`MAX_NODES`] nodes, when it is coarsened to fit.
//!
//! No data: a node whose interpolation needs a pixel without data is an error naming the
//! pixel and the node (the ground under the mission must be known: a blimp 5 m above a filled
//! hole is 5 m above a guess). Pixels without data that the area does not need are fine
//! (real DEM tiles have no-data collars). A node outside the raster's extent is the error
//! "the mission area leaves the raster".

use super::crs::Crs;
use super::extent::Extent;
use super::georef::{Georef, MAX_NODES};
use super::map_grid::{MapGrid, Sample};
use super::raster::Raster;
use super::raster_error::RasterError;
use super::source::GeoGrid;
use rayon::prelude::*;
use std::path::Path;

/// The pixel sides `pixel` (map units) in metres at the local origin, given the local →
/// WGS84 conversion (geographic pixels are measured there; UTM pixels are metres already).
fn ground_size(
    pixel: [f64; 2],
    crs: &Crs,
    to_wgs84: &(dyn Fn([f64; 2]) -> (f64, f64) + Sync),
) -> [f64; 2] {
    if !crs.is_geographic() {
        return pixel;
    }
    // Degrees per metre east and north at the origin, from a 100 m step.
    let (lat0, lon0) = to_wgs84([0.0, 0.0]);
    let (_, lon_e) = to_wgs84([0.0, 100.0]);
    let (lat_n, _) = to_wgs84([100.0, 0.0]);
    [
        pixel[0] * 100.0 / (lon_e - lon0).abs(),
        pixel[1] * 100.0 / (lat_n - lat0).abs(),
    ]
}

/// `lon` moved by whole turns to within half a turn of `centre` (degrees): a geographic
/// raster that spans the antimeridian, say longitudes 179.5 to 180.5, holds the point at
/// -179.8 as 180.2.
pub fn wrap_near(lon: f64, centre: f64) -> f64 {
    let turns = ((lon - centre) / 360.0).round();
    if turns.is_finite() {
        lon - 360.0 * turns
    } else {
        lon
    }
}

/// The map rectangle `[x_lo, x_hi, y_lo, y_hi]` of map points `p`; `None` for no finite one.
fn bounding_box(p: impl Iterator<Item = [f64; 2]>) -> Option<[f64; 4]> {
    let mut b = [
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    ];
    for [x, y] in p.filter(|q| q[0].is_finite() && q[1].is_finite()) {
        b = [b[0].min(x), b[1].max(x), b[2].min(y), b[3].max(y)];
    }
    (b[0] <= b[1]).then_some(b)
}

/// Resamples `grid` (in `crs`, read from `path`) onto a local lattice covering `needed`.
/// `to_wgs84` is the mission site's local `[x, y]` → `(lat, lon)` in degrees.
pub fn resample(
    grid: &GeoGrid,
    crs: Crs,
    needed: Extent,
    to_wgs84: &(dyn Fn([f64; 2]) -> (f64, f64) + Sync),
    path: &Path,
) -> Result<Raster, RasterError> {
    let ground = ground_size(grid.pixel(), &crs, to_wgs84);
    let extent = grid.extent();
    let centre_x = (extent[0] + extent[1]) / 2.0;
    let to_map = |lat: f64, lon: f64| -> [f64; 2] {
        let [mx, my] = crs.from_wgs84(lat, lon);
        if crs.is_geographic() {
            [wrap_near(mx, centre_x), my]
        } else {
            [mx, my]
        }
    };
    let (h, [nx, ny]) = spacing(ground, &needed, path)?;
    let node_at = |k: usize| -> [f64; 2] {
        let (i, j) = (k / ny, k % ny);
        [needed.x_lo + i as f64 * h, needed.y_lo + j as f64 * h]
    };
    let window = window_under(grid, [nx, ny], h, |k| {
        let (lat, lon) = to_wgs84(node_at(k));
        to_map(lat, lon)
    })?;
    // The height at local (x, y), or why there is none.
    let at = |x: f64, y: f64| -> Result<f64, RasterError> {
        let (lat, lon) = to_wgs84([x, y]);
        let [mx, my] = to_map(lat, lon);
        let sample = window
            .as_ref()
            .map_or(Sample::Outside, |w| w.sample(mx, my));
        height_or_why(sample, path, (crs, extent), [x, y], (lat, lon), [mx, my])
    };
    let node = |k: usize| -> Result<f64, RasterError> {
        let [x, y] = node_at(k);
        // The last nodes lie up to a spacing past the needed area: where the raster ends (or
        // has no data) there, they hold the height at the needed area's edge.
        let tol = 1e-9 * h;
        let beyond = x > needed.x_hi + tol || y > needed.y_hi + tol;
        match at(x, y) {
            Err(_) if beyond => at(x.min(needed.x_hi), y.min(needed.y_hi)),
            r => r,
        }
    };
    let z = heights(nx * ny, node)?;
    let raster = Raster::from_local(nx, ny, h, needed.x_lo, needed.y_lo, z).ok_or_else(|| {
        RasterError::Format {
            path: path.to_path_buf(),
            message: "the resampled heights are not finite".to_string(),
        }
    })?;
    let (rows, cols) = grid.shape();
    Ok(raster.with_georef(Georef {
        file: path.to_path_buf(),
        crs,
        rows,
        cols,
        pixel: grid.pixel(),
        extent,
        ground,
        nodata: window.as_ref().map_or(0, |w| w.nodata_count()),
        read: window.as_ref().map_or(0, |w| w.rows * w.cols),
    }))
}

/// The lattice's spacing (m) and its nodes along x and y: half the raster's finer ground
/// pixel side, coarsened until the lattice has at most [`MAX_NODES`] nodes; refused for
/// pixels or an area without a finite positive size.
fn spacing(
    ground: [f64; 2],
    needed: &Extent,
    path: &Path,
) -> Result<(f64, [usize; 2]), RasterError> {
    let span = [needed.x_hi - needed.x_lo, needed.y_hi - needed.y_lo];
    let mut h = ground[0].min(ground[1]) / 2.0;
    // Saturating: an area of 1e63 m (a valid f64 the fuzzer found) counts usize::MAX nodes,
    // and the coarsening below then brings it to MAX_NODES.
    let count = |h: f64| -> [usize; 2] {
        span.map(|s| {
            let cells = ((s / h).ceil() as usize).max(1);
            cells.saturating_add(1)
        })
    };
    if !(h.is_finite() && h > 0.0) {
        return Err(RasterError::Format {
            path: path.to_path_buf(),
            message: format!("pixels of {ground:?} m on the ground, expected sizes > 0"),
        });
    }
    if !span.iter().all(|s| s.is_finite()) {
        return Err(RasterError::Format {
            path: path.to_path_buf(),
            message: format!(
                "the mission area spans {span:?} m, expected finite sizes to resample onto"
            ),
        });
    }
    while count(h)[0].saturating_mul(count(h)[1]) > MAX_NODES {
        h *= 1.1;
    }
    Ok((h, count(h)))
}

/// The raster's pixels under the lattice of `[nx, ny]` nodes `h` apart (`map_of_node`: a
/// node's index to its map point): those in the map rectangle of its boundary, a pixel
/// round it; `None` when no boundary node has a finite map point.
fn window_under(
    grid: &GeoGrid,
    [nx, ny]: [usize; 2],
    h: f64,
    map_of_node: impl Fn(usize) -> [f64; 2],
) -> Result<Option<MapGrid>, RasterError> {
    // The image of the area's edge bounds the image of the area. The edge is taken every
    // kilometre or closer, where a projected straight line bows from its chord by L²/8R, 2 cm
    // at most, far less than the pixel added.
    let stride = ((1000.0 / h).floor() as usize).max(1);
    let along = |n: usize| (0..n).step_by(stride).chain([n - 1]);
    let boundary = along(nx)
        .flat_map(|i| [i * ny, i * ny + ny - 1])
        .chain(along(ny).flat_map(|j| [j, (nx - 1) * ny + j]));
    let bbox = bounding_box(boundary.map(map_of_node));
    match bbox {
        Some(b) => grid.read_under(b),
        None => Ok(None),
    }
}

/// The raster's height at a node (local `[x, y]`, at `(lat, lon)`, map point `[mx, my]`), or
/// why there is none: outside the raster's extent, or a pixel without data.
fn height_or_why(
    sample: Sample,
    path: &Path,
    (crs, extent): (Crs, [f64; 4]),
    [x, y]: [f64; 2],
    (lat, lon): (f64, f64),
    [mx, my]: [f64; 2],
) -> Result<f64, RasterError> {
    match sample {
        Sample::Height(z) => Ok(z),
        Sample::Outside => Err(RasterError::Leaves {
            path: path.to_path_buf(),
            crs,
            local: [x, y],
            lat,
            lon,
            map: [mx, my],
            extent,
        }),
        Sample::NoData { row, col } => Err(RasterError::NoDataUnder {
            path: path.to_path_buf(),
            row,
            col,
            local: [x, y],
            lat,
            lon,
        }),
    }
}

/// The heights of nodes `0..n`, in parallel, stopping at the first failing node any thread
/// meets: an area that leaves the raster is refused after a few nodes, not after all of them
/// (it was 8 s for an area of 4 million nodes, fuzz/regressions/mission/area-1e63-over-a-geotiff).
/// The error reported is then the first failing node in lattice order, so the message does
/// not depend on threads.
fn heights(
    n: usize,
    node: impl Fn(usize) -> Result<f64, RasterError> + Sync + Send,
) -> Result<Vec<f64>, RasterError> {
    match (0..n)
        .into_par_iter()
        .map(&node)
        .collect::<Result<Vec<f64>, _>>()
    {
        Ok(z) => Ok(z),
        Err(met) => {
            let first = (0..n).into_par_iter().position_first(|k| node(k).is_err());
            Err(match first.map(&node) {
                Some(Err(e)) => e,
                _ => met,
            })
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mission::Site;
    use crate::terrain::source::{open, Format, Opened};
    use crate::terrain::HeightMap;
    use std::path::PathBuf;

    /// The site and the ground `scripts/make-geo-fixtures.py` sampled the fixtures from (at
    /// each pixel centre, converted to the local plane by PROJ, not by leeway).
    const SITE: Site = Site {
        lat_deg: 36.33,
        lon_deg: -84.18,
    };

    fn ground(x: f64, y: f64) -> f64 {
        300.0 + 0.08 * x - 0.05 * y
            + 20.0 * (-((x - 30.0).powi(2) + (y + 20.0).powi(2)) / (2.0 * 60.0 * 60.0)).exp()
    }

    fn fixture(name: &str) -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("mission/fixtures/geo")
            .join(name)
    }

    fn area(half: f64) -> Extent {
        Extent {
            x_lo: -half,
            x_hi: half,
            y_lo: -half,
            y_hi: half,
        }
    }

    fn load(name: &str, needed: Extent) -> Result<Raster, RasterError> {
        load_with(name, needed, &|p| SITE.to_geodetic(p))
    }

    /// [`load`] through another local → WGS84 conversion (one that counts its calls).
    fn load_with(
        name: &str,
        needed: Extent,
        to_wgs84: &(dyn Fn([f64; 2]) -> (f64, f64) + Sync),
    ) -> Result<Raster, RasterError> {
        let path = fixture(name);
        let Opened::Georeferenced { grid, crs, .. } = open(&path, Format::of(&path).unwrap())?
        else {
            panic!("{name} is georeferenced");
        };
        resample(&grid, crs, needed, to_wgs84, &path)
    }

    /// Every CRS we read, GeoTIFF and ESRI ASCII + .prj as GDAL wrote them: the resampled
    /// ground matches the known ground within the two bilinear steps' error (the bump's
    /// curvature: ~4 cm on 5 m pixels, ~18 cm on 10 m), where a frame error of half a metre
    /// would show as 5 cm on the 9 % slope of the 5 m rasters.
    #[test]
    fn utm_and_geographic_rasters_give_the_known_ground() {
        for (name, crs, tol) in [
            ("utm16n.tif", 32616, 0.05),
            ("utm16n.asc", 32616, 0.2),
            ("wgs84.tif", 4326, 0.05),
            ("nad83.asc", 4269, 0.05),
        ] {
            let r = load(name, area(100.5)).unwrap_or_else(|e| panic!("{e}"));
            let g = r.georef().unwrap();
            assert_eq!(g.crs.epsg(), crs, "{name}");
            let mut worst = 0.0f64;
            for i in 0..=40 {
                for j in 0..=40 {
                    let (x, y) = (-100.0 + 5.0 * i as f64, -100.0 + 5.0 * j as f64);
                    worst = worst.max((r.height(x, y) - ground(x, y)).abs());
                }
            }
            assert!(worst < tol, "{name}: worst {worst} m");
            // The lattice follows the DEM's ground resolution.
            let res = r.resolution().unwrap();
            assert!(res <= g.ground[0].min(g.ground[1]) + 1e-9, "{name}: {res}");
        }
        // Geographic pixels measured on the ground: 0.00005 deg is 5.55 m north, 4.48 m east.
        let g = load("wgs84.tif", area(100.5)).unwrap();
        let [gx, gy] = g.georef().unwrap().ground;
        assert!(
            (gx - 4.484).abs() < 0.01 && (gy - 5.548).abs() < 0.01,
            "{gx} {gy}"
        );
    }

    /// The collar (the 8 westernmost pixel columns, 40 m) has no data: an area clear of it
    /// loads, an area reaching into it names a missing pixel of column 8 or less.
    #[test]
    fn nodata_outside_the_area_is_fine_inside_it_is_named() {
        // Only the pixels under the area (and one round it) are read: none of the collar.
        let r = load("utm16n-collar.tif", area(100.5)).unwrap();
        assert_eq!(r.georef().unwrap().nodata, 0);
        let wider = Extent {
            y_lo: -106.0,
            ..area(100.5)
        };
        let r = load("utm16n-collar.tif", wider).unwrap();
        assert!(r.georef().unwrap().nodata > 0);
        let wide = Extent {
            y_lo: -140.0,
            ..area(100.5)
        };
        let e = load("utm16n-collar.tif", wide).unwrap_err();
        let RasterError::NoDataUnder { col, local, .. } = &e else {
            panic!("{e}");
        };
        assert!(*col <= 8 && local[1] < -100.0, "{e}");
        let text = e.to_string();
        assert!(
            text.contains("has no data, and the mission area needs it"),
            "{text}"
        );
        assert!(text.contains("utm16n-collar.tif"), "{text}");
    }

    /// Found by the mission fuzz target from a GeoTIFF seed: `hi = 1e63` overflowed the node
    /// count (`fuzz/regressions/mission/area-1e63-over-a-geotiff`). Now a huge area is
    /// coarsened and leaves the raster, and an infinite one is refused by name.
    #[test]
    fn an_area_too_wide_to_count_is_refused_not_overflowed() {
        let huge = Extent {
            x_hi: 1.07e63,
            ..area(100.5)
        };
        let e = load("utm16n.tif", huge).unwrap_err().to_string();
        assert!(e.contains("the mission area leaves the raster"), "{e}");
        let infinite = Extent {
            x_lo: -1e308,
            x_hi: 1e308,
            ..area(100.5)
        };
        let e = load("utm16n.tif", infinite).unwrap_err().to_string();
        assert!(e.contains("expected finite sizes"), "{e}");
    }

    /// An area that leaves the raster at once is refused after a few nodes, not after the
    /// 4 million of its lattice (8 s, found replaying the fuzz regressions), and the node
    /// named is still the first in lattice order.
    #[test]
    fn an_area_off_the_raster_is_refused_without_resampling_it_all() {
        let converted = std::sync::atomic::AtomicUsize::new(0);
        let to_wgs84 = |p: [f64; 2]| {
            converted.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            SITE.to_geodetic(p)
        };
        // 100 km of area south-west of the 300 m raster: 4 million nodes once coarsened.
        let far = Extent {
            x_lo: -100_000.0,
            x_hi: 0.0,
            y_lo: -100_000.0,
            y_hi: 0.0,
        };
        let e = load_with("utm16n.tif", far, &to_wgs84).unwrap_err();
        let RasterError::Leaves { local, .. } = &e else {
            panic!("{e}");
        };
        assert_eq!(*local, [-100_000.0, -100_000.0], "{e}");
        let n = converted.load(std::sync::atomic::Ordering::Relaxed);
        assert!(n < 10_000, "{n} nodes converted for a refusal");
    }

    #[test]
    fn an_area_leaving_the_raster_is_named_in_both_frames() {
        let e = load("utm16n.tif", area(180.0)).unwrap_err().to_string();
        assert!(e.contains("EPSG:32616 (WGS 84 / UTM zone 16N)"), "{e}");
        assert!(
            e.contains("the mission area leaves the raster: local (x, y) = (-180.00"),
            "{e}"
        );
        assert!(
            e.contains("outside its extent E [752975.00, 753275.00]"),
            "{e}"
        );
        let e = load("wgs84.tif", area(180.0)).unwrap_err().to_string();
        assert!(
            e.contains("in the raster's CRS") && e.contains("lon [-84.1818000"),
            "{e}"
        );
    }

    /// A raster over the antimeridian, written in the test: heights a plane in the raster's
    /// own coordinates `z = 100 + gx * (X - X0) + gy * (Y - Y0)`, which bilinear reproduces
    /// exactly, so the resampled height at every node is the plane at the node's map point.
    fn across_180(
        dir: &Path,
        name: &str,
        epsg: u16,
        corner: [f64; 2],
        pixel: f64,
        n: u32,
    ) -> PathBuf {
        use crate::terrain::test_tiff::{write, Tags};
        let keys: Vec<(u16, u16)> = if epsg == 4326 {
            vec![(1024, 2), (2048, 4326)]
        } else {
            vec![(1024, 1), (3072, epsg)]
        };
        let mut z = Vec::new();
        for r in 0..n {
            for c in 0..n {
                z.push((100.0 + 3.0 * c as f64 - 2.0 * r as f64) as f32);
            }
        }
        write(
            dir,
            name,
            n,
            n,
            &z,
            &Tags::north_up(corner[0], corner[1], pixel, &keys),
        )
    }

    /// The antimeridian: a UTM zone 60 raster taking an area that reaches east of 180°
    /// (the longitude from the central meridian wrapped, not -357°), and a geographic raster
    /// spanning longitudes 179.995 to 180.005 taking an area either side of 180° (longitude
    /// -179.998 read as 180.002); a geographic raster ending at 180° refuses the area by name.
    #[test]
    fn an_area_across_the_antimeridian_is_read_from_a_raster_spanning_it() {
        let dir = tempfile::tempdir().unwrap();
        let site = Site {
            lat_deg: 52.0,
            lon_deg: 179.9995,
        };
        let to_wgs84 = |p: [f64; 2]| site.to_geodetic(p);
        let check = |path: &Path, plane: &dyn Fn(f64, f64) -> f64| -> Result<f64, RasterError> {
            let Opened::Georeferenced { grid, crs, .. } = open(path, Format::GeoTiff)? else {
                panic!("georeferenced");
            };
            let r = resample(&grid, crs, area(100.5), &to_wgs84, path)?;
            let mut worst = 0.0f64;
            for (x, y) in [(-100.0, -100.0), (0.0, 0.0), (100.0, 100.0), (37.0, 90.0)] {
                let (lat, lon) = to_wgs84([x, y]);
                let [mx, my] = crs.from_wgs84(lat, lon);
                let mx = if crs.is_geographic() {
                    wrap_near(mx, 180.0)
                } else {
                    mx
                };
                worst = worst.max((r.height(x, y) - plane(mx, my)).abs());
            }
            Ok(worst)
        };
        // Zone 60: 1 km of 10 m pixels round the site's easting.
        let [e, n] = Crs::from_epsg(32660).unwrap().from_wgs84(52.0, 180.0);
        let (e0, n0) = (
            (e / 10.0).round() * 10.0 - 500.0,
            (n / 10.0).round() * 10.0 + 500.0,
        );
        let utm = across_180(dir.path(), "z60.tif", 32660, [e0, n0], 10.0, 100);
        let plane = |x: f64, y: f64| 100.0 + 0.3 * (x - e0 - 5.0) + 0.2 * (y - n0 + 5.0);
        let worst = check(&utm, &plane).unwrap_or_else(|e| panic!("{e}"));
        assert!(worst < 1e-6, "zone 60: {worst} m");
        let px = 0.0001;
        let geo = across_180(dir.path(), "geo.tif", 4326, [179.995, 52.005], px, 100);
        let plane = |x: f64, y: f64| {
            100.0 + 3.0 * (x - 179.995 - px / 2.0) / px + 2.0 * (y - 52.005 + px / 2.0) / px
        };
        let worst = check(&geo, &plane).unwrap_or_else(|e| panic!("{e}"));
        assert!(worst < 1e-6, "geographic: {worst} m");
        let west = across_180(dir.path(), "west.tif", 4326, [179.99, 52.005], px, 100);
        let e = check(&west, &plane).unwrap_err().to_string();
        assert!(e.contains("the mission area leaves the raster"), "{e}");
        assert!(e.contains("lon [179.9900000, 180.0000000]"), "{e}");
    }

    #[test]
    fn a_crs_we_do_not_read_is_named() {
        let path = fixture("webmercator.tif");
        let e = open(&path, Format::GeoTiff).unwrap_err().to_string();
        assert!(
            e.contains("webmercator.tif: coordinate system: ProjectedCSTypeGeoKey is EPSG:3857"),
            "{e}"
        );
    }
}
