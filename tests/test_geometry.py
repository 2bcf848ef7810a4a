import numpy as np
import pytest

from pour_gym import BOTTLES, CUPS, Container, get_bottle, get_cup
from pour_gym.world.geometry import SEG_INNER


@pytest.mark.parametrize("name", sorted(CUPS) + sorted(BOTTLES))
def test_volume_height_inverse(name):
    c = {**CUPS, **BOTTLES}[name]
    h = np.linspace(0, c.inner_height * 1e3, 50)
    np.testing.assert_allclose(c.height_mm(c.volume_ml(h)), h, atol=1e-6)
    # Exact for a frustum layer at the bottom: 1 mm of the first profile segment.
    r0 = c.bottom_radius
    r1 = float(np.interp(1e-3, c.profile_z, c.profile_r))
    frustum = np.pi * 1e-3 * (r0 * r0 + r0 * r1 + r1 * r1) / 3.0
    assert c.volume_ml(1.0) == pytest.approx(frustum * 1e6, rel=1e-6)


def test_paper_dimensions():
    assert CUPS["blue"].bottom_radius * 2 == pytest.approx(0.075)
    assert CUPS["text"].bottom_radius * 2 == pytest.approx(0.05)
    assert CUPS["patterned"].bottom_radius * 2 == pytest.approx(0.06)
    widest_top = {n: c.opening_radius for n, c in CUPS.items()}
    assert max(widest_top, key=widest_top.get) == "patterned"
    # "The patterned cup is also the widest": at every height the grid fills (20-70 mm).
    for h in np.linspace(0.020, 0.070, 11):
        radius = {n: float(np.interp(h, c.profile_z, c.profile_r)) for n, c in CUPS.items()}
        assert max(radius, key=radius.get) == "patterned", h
    assert BOTTLES["small_opening"].opening_radius * 2 == pytest.approx(0.025)
    assert BOTTLES["wide_opening"].opening_radius * 2 == pytest.approx(0.045)
    for b in BOTTLES.values():
        assert b.capacity_ml > 600  # 500 ml plus headroom
    for c in CUPS.values():
        assert c.inner_height * 1e3 >= 90  # 70 mm targets with margin


def test_custom_container_and_bad_profiles():
    mug = Container("mug", profile_z=(0.0, 0.09), profile_r=(0.04, 0.04))
    assert mug.capacity_ml == pytest.approx(np.pi * 0.04**2 * 0.09 * 1e6)
    assert get_cup(mug) is mug
    with pytest.raises(ValueError, match="start at 0"):
        Container("bad", profile_z=(0.01, 0.09), profile_r=(0.04, 0.04))
    with pytest.raises(ValueError, match="equal length"):
        Container("bad", profile_z=(0.0, 0.09), profile_r=(0.04,))
    with pytest.raises(ValueError, match="positive"):
        Container("bad", profile_z=(0.0, 0.09), profile_r=(0.04, -0.01))


@pytest.mark.parametrize("name", sorted(CUPS) + sorted(BOTTLES))
def test_wall_normals_point_out_of_the_material(name):
    c = {**CUPS, **BOTTLES}[name]
    segs, normals, kinds = c.wall_segments()
    mid = 0.5 * (segs[:, :2] + segs[:, 2:])
    out = mid + 1e-4 * normals
    inside = mid - 1e-4 * normals

    def in_wall(pts):
        rho, z = pts[:, 0], pts[:, 1]
        zc = np.clip(z - c.bottom_thickness, 0, c.inner_height)
        body = (z >= 0) & (z <= c.rim_z) & (np.abs(rho) <= c.outer_radius(zc))
        return body & ~c.in_cavity(np.abs(rho), z)

    assert not in_wall(out).any()
    assert in_wall(inside).all()
    # The inner skin's normals point into the cavity.
    assert c.in_cavity(np.abs(out[kinds == SEG_INNER, 0]), out[kinds == SEG_INNER, 1]).all()


@pytest.mark.parametrize("name", sorted(CUPS) + sorted(BOTTLES))
def test_mesh_is_closed(name):
    verts, idx = {**CUPS, **BOTTLES}[name].mesh(segments=24)
    tris = idx.reshape(-1, 3)
    edges = {}
    for t in tris:
        for a, b in ((t[0], t[1]), (t[1], t[2]), (t[2], t[0])):
            edges[(a, b)] = edges.get((a, b), 0) + 1
    # Every directed edge is matched by its reverse: a closed, consistently wound surface.
    degenerate = {(a, b) for (a, b) in edges if np.allclose(verts[a], verts[b])}
    for (a, b), n in edges.items():
        if (a, b) in degenerate:
            continue
        assert edges.get((b, a), 0) == n


def test_unknown_names():
    with pytest.raises(ValueError, match="blue, patterned, text"):
        get_cup("mug")
    with pytest.raises(ValueError, match="small_opening, wide_opening"):
        get_bottle("jar")


@pytest.mark.parametrize("name", sorted(CUPS) + sorted(BOTTLES))
def test_capacity_is_the_closed_form_frustum_volume(name):
    c = get_cup(name) if name in CUPS else get_bottle(name)
    z, r = np.asarray(c.profile_z), np.asarray(c.profile_r)
    exact = sum(
        np.pi * (z1 - z0) * (r0 * r0 + r0 * r1 + r1 * r1) / 3.0
        for z0, z1, r0, r1 in zip(z[:-1], z[1:], r[:-1], r[1:], strict=True)
    )
    assert c.capacity_ml == pytest.approx(exact * 1e6, rel=1e-6)
    # Half the height of a straight cylinder section holds half its volume.
    if len(z) == 2 and r[0] == r[1]:
        assert c.volume_ml(z[1] * 500) == pytest.approx(exact * 5e5, rel=1e-4)
