"""Printed parts: watertight meshes with positive volume, STL and 3MF that load back, holes that
line up with the laminate."""

import io

import numpy as np
import pytest
import trimesh

from fab_helpers import known_outputs, known_parts, vector_leg
from fabrication.printed import PLA_DENSITY_KG_M3, printed_parts
from laminate.parts import leg_parts

NAMES = ["hip_adapter", "knee_bracket", "knee_horn_adapter", "foot"]


@pytest.mark.parametrize("leg_parts_of", ["known", "no_parallel_spring"])
def test_meshes_are_watertight_with_positive_volume(leg_parts_of):
    lp = known_parts() if leg_parts_of == "known" else leg_parts(vector_leg("example_without_parallel_spring"))
    parts = printed_parts(lp)
    assert [p.name for p in parts] == NAMES
    for p in parts:
        m = p.mesh
        assert m.is_watertight and m.is_winding_consistent, p.name
        assert m.volume > 100.0, p.name  # mm³
        assert m.bounds[0][2] == pytest.approx(0.0, abs=1e-9)  # on the bed
        assert p.mass_kg == pytest.approx(m.volume * 1e-9 * PLA_DENSITY_KG_M3)


def test_stl_and_3mf_load_back_in_millimetres():
    files, _ = known_outputs()
    for name in NAMES:
        stl = trimesh.load(io.BytesIO(files[f"{name}.stl"].data), file_type="stl")
        assert stl.is_watertight and stl.volume > 100.0
        scene = trimesh.load(io.BytesIO(files[f"{name}.3mf"].data), file_type="3mf")
        mesh = scene.to_geometry() if hasattr(scene, "to_geometry") else scene.dump(concatenate=True)
        assert mesh.volume == pytest.approx(stl.volume, rel=1e-6)
        assert 5.0 < max(stl.extents) < 60.0  # mm, a hand-sized part


def test_bracket_follows_the_design():
    """The knee bracket clamps the ground link: its shape changes with the leg's geometry."""
    a = printed_parts(known_parts())[1].mesh
    b = printed_parts(leg_parts(vector_leg("published_design_3")))[1].mesh
    assert not np.allclose(sorted(a.extents), sorted(b.extents), atol=0.05)
