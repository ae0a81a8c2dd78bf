"""Cut files: DXF audit, units, closed outlines, operation layers and colours; SVG in mm; PNGs."""

import io
import math
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from shapely.geometry import LineString, Point, Polygon, box

from fab_helpers import known_outputs
from fabrication.arcs import flatten, ring_to_bulges
from fabrication.files import iter_lwpolylines, read_dxf


def _dxfs():
    files, _ = known_outputs()
    return {p: f.data for p, f in files.items() if p.endswith(".dxf")}


def test_one_dxf_svg_png_per_layer_plus_release():
    files, summary = known_outputs()
    for layer in summary["layers"]:
        stem = f"{layer['index']:02d}_{layer['name']}"
        for ext in ("dxf", "svg", "png"):
            assert f"{stem}.{ext}" in files
    for name in ("release.dxf", "release.svg", "release.png", "bom.csv", "bom.md", "plan.md", "manifest.json"):
        assert name in files
    assert len(summary["layers"]) == 7


@pytest.mark.parametrize("name", sorted(_dxfs()))
def test_dxf_audits_clean_in_mm_with_closed_plain_polylines(name):
    data = _dxfs()[name]
    doc = read_dxf(data)
    auditor = doc.audit()
    assert not auditor.has_errors, [str(e) for e in auditor.errors]
    assert doc.header["$INSUNITS"] == 4
    msp = doc.modelspace()
    entities = list(msp)
    assert entities and all(e.dxftype() == "LWPOLYLINE" for e in entities)
    assert all(e.closed for e in entities)
    colours = {}
    for layer in doc.layers:
        if layer.dxf.name in {e.dxf.layer for e in entities}:
            colours[layer.dxf.name] = layer.color
    assert all(c not in (0, 256) for c in colours.values())
    assert len(set(colours.values())) == len(colours)  # one distinct colour per operation
    assert all(e.dxf.color == 256 for e in entities)  # BYLAYER


def test_arcs_are_bulges_not_chords():
    data = _dxfs()["07_stiffener.dxf"]
    doc = read_dxf(data)
    inner = [e for e in doc.modelspace() if e.dxf.layer == "CUT_INNER"]
    circles = [e for e in inner if len(e) == 2]
    assert circles and all(abs(abs(b) - 1.0) < 1e-12 for e in circles for *_, b in e.get_points("xyb"))
    # the femur outline keeps its round ends as a few bulged vertices, not dozens of chords
    outer = [e for e in doc.modelspace() if e.dxf.layer == "CUT_OUTER"]
    assert any(any(abs(v[4]) > 1e-6 for v in e.get_points()) for e in outer)


def test_fast_reader_agrees_with_ezdxf():
    for name, data in _dxfs().items():
        doc = read_dxf(data)
        ours = list(iter_lwpolylines(data))
        theirs = [(e.dxf.layer, [tuple(v) for v in e.get_points("xyb")]) for e in doc.modelspace()]
        assert len(ours) == len(theirs)
        for (l1, v1), (l2, v2) in zip(ours, theirs):
            assert l1 == l2 and np.allclose(v1, v2)


def test_svg_is_in_millimetres_without_fill():
    files, summary = known_outputs()
    root = ET.fromstring(files["01_fiberglass_thin.svg"].data)
    assert root.get("width").endswith("mm") and root.get("height").endswith("mm")
    w, h = float(root.get("width")[:-2]), float(root.get("height")[:-2])
    assert root.get("viewBox").split() == ["0", "0", f"{w:.3f}", f"{h:.3f}"]
    assert [w, h] == pytest.approx(summary["panel_mm"], abs=0.5)
    groups = root.findall("{http://www.w3.org/2000/svg}g")
    assert groups and all(g.get("fill") == "none" for g in groups)
    paths = root.findall(".//{http://www.w3.org/2000/svg}path")
    assert paths and any(" A " in p.get("d") for p in paths) and all(p.get("d").endswith("Z") for p in paths)


def test_previews_are_pngs_rendered_to_scale():
    from PIL import Image

    files, summary = known_outputs()
    for name, f in files.items():
        if name.endswith(".png"):
            img = Image.open(io.BytesIO(f.data))
            assert img.format == "PNG" and img.size[0] > 300
    img = Image.open(io.BytesIO(files["03_polyester.png"].data))
    assert img.size[0] == pytest.approx(summary["panel_mm"][0] * 4 + 17, abs=3)  # 4 px per mm


def test_ring_to_bulges_restores_circles_and_keeps_corners():
    circle = np.asarray(Point(3, 4).buffer(2, quad_segs=16).exterior.coords)
    v = ring_to_bulges(circle, 1e-9)
    assert len(v) == 2 and abs(abs(v[0][2]) - 1) < 1e-12
    assert Polygon(flatten(v, 200)).area == pytest.approx(math.pi * 4, rel=1e-4)
    rect = np.asarray(box(0, 0, 5, 2).exterior.coords)
    assert [b for *_, b in ring_to_bulges(rect, 1e-9)] == [0.0] * 4
    stadium = np.asarray(LineString([(0, 0), (10, 0)]).buffer(3, quad_segs=16).exterior.coords)
    sv = ring_to_bulges(stadium, 1e-9)
    assert len(sv) == 4 and sum(abs(b) > 0 for *_, b in sv) == 2
    assert Polygon(flatten(sv, 200)).area == pytest.approx(60 + math.pi * 9, rel=1e-4)
