#!/usr/bin/env python3
"""Open a `leeway export` GeoJSON file with GDAL's OGR GeoJSON driver (what QGIS reads it with,
through fiona) and validate it with the `geojson` package; print the CRS, the feature count
by kind and geometry type. Not run by the tests (they check RFC 7946's shape in Rust).

    python3 -m venv /tmp/geo && /tmp/geo/bin/pip install fiona geojson
    /tmp/geo/bin/python scripts/check-geojson.py out.geojson
"""
import collections
import sys

import fiona
import geojson


def main(path):
    with fiona.open(path) as src:
        print("OGR driver", src.driver, "crs", src.crs, "features", len(src))
        print(dict(collections.Counter(f["properties"]["kind"] for f in src)))
        print(dict(collections.Counter(f["geometry"]["type"] for f in src)))
    with open(path) as f:
        doc = geojson.load(f)
    print("geojson valid:", doc.is_valid)
    return 0 if doc.is_valid else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
