//! PURE: the transverse Mercator projection by Krüger's series to sixth order in the third
//! flattening `n`, as given by C. F. F. Karney, "Transverse Mercator with an accuracy of a
//! few nanometers", J. Geodesy 85 (2011) 475-485, eqs. 7-11 and 35: exact to well under a
//! millimetre within 3 900 km (35° at the equator) of the central meridian, where the
//! Snyder series the `utm` crate used is 1.78 m off 15° out (5 cm at 9°).
//!
//! The longitude from the central meridian is wrapped into [-180°, 180°) first, so a zone
//! next to the antimeridian (zones 60 and 1) takes points on its other side.

/// WGS 84 semi-major axis, metres.
const A: f64 = 6_378_137.0;
/// WGS 84 flattening (GRS 80's, for NAD83, differs by 1e-11: 0.1 mm in a zone).
const F: f64 = 1.0 / 298.257_223_563;
/// UTM's scale on the central meridian.
pub const UTM_K0: f64 = 0.9996;

/// Karney (2011) eq. 35: the coefficients α₁..α₆ of the series from the conformal sphere
/// to the ellipsoid's transverse Mercator, polynomials in `n`.
fn alpha(n: f64) -> [f64; 6] {
    let n2 = n * n;
    let n3 = n2 * n;
    let n4 = n3 * n;
    let n5 = n4 * n;
    let n6 = n5 * n;
    [
        n / 2.0 - 2.0 / 3.0 * n2 + 5.0 / 16.0 * n3 + 41.0 / 180.0 * n4 - 127.0 / 288.0 * n5
            + 7891.0 / 37800.0 * n6,
        13.0 / 48.0 * n2 - 3.0 / 5.0 * n3 + 557.0 / 1440.0 * n4 + 281.0 / 630.0 * n5
            - 1_983_433.0 / 1_935_360.0 * n6,
        61.0 / 240.0 * n3 - 103.0 / 140.0 * n4
            + 15061.0 / 26880.0 * n5
            + 167_603.0 / 181_440.0 * n6,
        49561.0 / 161_280.0 * n4 - 179.0 / 168.0 * n5 + 6_601_661.0 / 7_257_600.0 * n6,
        34729.0 / 80640.0 * n5 - 3_418_889.0 / 1_995_840.0 * n6,
        212_378_941.0 / 319_334_400.0 * n6,
    ]
}

/// `lon` in degrees wrapped into [-180, 180).
pub fn wrap_180(lon: f64) -> f64 {
    let w = (lon + 180.0).rem_euclid(360.0) - 180.0;
    if w.is_finite() {
        w
    } else {
        lon
    }
}

/// The transverse Mercator `[x, y]` (metres east of the central meridian and north of the
/// equator, scale `k0` on the central meridian) of the WGS 84 latitude `lat` and longitude
/// `lon` (degrees), for the central meridian `lon0` (degrees).
pub fn forward(lat: f64, lon: f64, lon0: f64, k0: f64) -> [f64; 2] {
    let n = F / (2.0 - F);
    let e = (F * (2.0 - F)).sqrt();
    // Karney eq. 14: the rectifying radius.
    let rect = A / (1.0 + n) * (1.0 + n * n / 4.0 + n.powi(4) / 64.0 + n.powi(6) / 256.0);
    let lam = wrap_180(lon - lon0).to_radians();
    let phi = lat.clamp(-90.0, 90.0).to_radians();
    // Eqs. 7-9: the conformal latitude's tangent, then the sphere's transverse Mercator.
    let (xi_p, eta_p) = if phi.abs() >= std::f64::consts::FRAC_PI_2 {
        (phi, 0.0)
    } else {
        let tau = phi.tan();
        let sigma = (e * (e * tau / (1.0 + tau * tau).sqrt()).atanh()).sinh();
        let tau_p = tau * (1.0 + sigma * sigma).sqrt() - sigma * (1.0 + tau * tau).sqrt();
        let (s, c) = lam.sin_cos();
        (tau_p.atan2(c), (s / (tau_p * tau_p + c * c).sqrt()).asinh())
    };
    // Eq. 11: Krüger's series.
    let mut xi = xi_p;
    let mut eta = eta_p;
    for (j, a) in alpha(n).iter().enumerate() {
        let k = 2.0 * (j + 1) as f64;
        xi += a * (k * xi_p).sin() * (k * eta_p).cosh();
        eta += a * (k * xi_p).cos() * (k * eta_p).sinh();
    }
    [k0 * rect * eta, k0 * rect * xi]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Against PROJ 9.5 (pyproj 3.7, `Transformer.from_crs(4326, "EPSG:326ZZ")`, whose UTM is
    /// the Poder/Engsager extended transverse Mercator, exact to a millimetre that far out):
    /// 15°, 18° and 30° from the central meridian, on the equator 35° out, near the pole,
    /// and across the antimeridian (zone 60 east of 180°, zone 1 west of it). Within 1 mm.
    #[test]
    #[allow(clippy::excessive_precision)]
    fn matches_proj_far_from_the_central_meridian_and_across_the_antimeridian() {
        for (zone, lat, lon, e, n) in [
            (31, 45.0, 18.0, 1682109.3293, 5093638.2073),
            (31, 30.0, 21.0, 2250360.6125, 3459187.9162),
            (31, 60.0, 33.0, 2132525.4644, 7034625.0110),
            (31, 0.0, 38.0, 4664389.6268, 0.0),
            (31, -40.0, -12.0, -782840.2958, -4537064.5428),
            (60, -16.5, -178.0, 1034179.8748, -1830875.8363),
            (1, 52.0, 179.0, 225451.7403, 5768595.5637),
            (60, 52.0, -179.5, 740240.8120, 5766823.6040),
            (31, 84.0, 3.0, 500000.0, 9328093.8306),
        ] {
            let lon0 = 6.0 * zone as f64 - 183.0;
            let [x, y] = forward(lat, lon, lon0, UTM_K0);
            assert!(
                (x + 500_000.0 - e).abs() < 1e-3 && (y - n).abs() < 1e-3,
                "zone {zone} {lat} {lon}: {} {y}",
                x + 500_000.0
            );
        }
    }

    /// GeographicLib's documented `GeoConvert -u` example: 33.3 N 44.4 E is
    /// `38n 444140.54 3684706.36`; the central meridian maps to x = 0, the equator to y = 0.
    #[test]
    fn geoconvert_example_and_the_axes() {
        let [x, y] = forward(33.3, 44.4, 45.0, UTM_K0);
        assert!((x + 500_000.0 - 444_140.54).abs() < 0.005, "{x}");
        assert!((y - 3_684_706.36).abs() < 0.005, "{y}");
        assert_eq!(forward(0.0, 45.0, 45.0, UTM_K0), [0.0, 0.0]);
        let [x, _] = forward(50.0, 9.0, 9.0, UTM_K0);
        assert!(x.abs() < 1e-9);
        assert_eq!(forward(90.0, 10.0, 9.0, 1.0)[0], 0.0);
        assert_eq!(wrap_180(181.0), -179.0);
        assert_eq!(wrap_180(-180.0), -180.0);
        assert_eq!(wrap_180(180.0), -180.0);
    }
}
