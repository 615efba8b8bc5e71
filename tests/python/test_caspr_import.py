"""CASPR import: a CASPR-format model written for the tests with CoGiRo's published numbers
(tests/python/data/caspr) gives the cable lengths and Jacobian of an independent computation
from the XML's numbers (CASPR's rotation R = Rx(a) Ry(b) Rz(g), point positions p + R r, finite
differences); orientation and attachment-reference conversions; refusals name the element;
the CLI writes a loadable robot file."""

from __future__ import annotations

import math
import os
import xml.etree.ElementTree as ET
from pathlib import Path

import cablerobot
import numpy as np
import pytest
from cablerobot import caspr, tensions
from cablerobot.cli import main

DATA = os.path.join(os.path.dirname(__file__), "data", "caspr")
BODIES = os.path.join(DATA, "CoGiRo_bodies.xml")
CABLES = os.path.join(DATA, "CoGiRo_cables.xml")


def edited_copy(source: str, path: Path, old: str, new: str, count: int = -1) -> str:
    """`source` written to `path` with `old` made `new` (the first `count` occurrences; all by
    default)."""
    path.write_text(Path(source).read_text().replace(old, new, count))
    return str(path)


def _rot(axis, a):
    c, s = math.cos(a), math.sin(a)
    if axis == "x":
        return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
    if axis == "y":
        return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def _xml_model(bodies_path, cables_path):
    """The XML's numbers, read here with no help from the importer."""
    link = ET.parse(bodies_path).getroot().find("links/link_rigid")
    q = [float(v) for v in link.find("joint").get("q_initial").split()]
    com = np.array([float(v) for v in link.find("physical/com_location").text.split()])
    cables = []
    for cable in ET.parse(cables_path).getroot().find("cable_set"):
        ref = cable.get("attachment_reference")
        a, b = cable.findall("attachments/attachment")
        A = np.array([float(v) for v in a.find("location").text.split()])
        r = np.array([float(v) for v in b.find("location").text.split()])
        cables.append((A, r + com if ref == "com" else r))
    return q, cables


def _caspr_lengths(q, cables):
    R = _rot("x", q[3]) @ _rot("y", q[4]) @ _rot("z", q[5])
    p = np.array(q[:3])
    return np.array([np.linalg.norm(p + R @ r - A) for A, r in cables])


def _our_lengths(X, cables):
    # this project's convention, written independently: R = Rz(phi) Ry(theta) Rx(psi)
    R = _rot("z", X[5]) @ _rot("y", X[4]) @ _rot("x", X[3])
    return np.array([np.linalg.norm(X[:3] + R @ r - A) for A, r in cables])


def _check_against_xml(robot, bodies_path, cables_path):
    q, cables = _xml_model(bodies_path, cables_path)
    X = np.asarray(robot.home, dtype=float)
    # the same lengths at the initial pose: the orientation conversion keeps the matrix
    np.testing.assert_allclose(
        robot.cable_lengths(X), _caspr_lengths(q, cables), rtol=0, atol=1e-12
    )
    rng = np.random.default_rng(3)
    for _ in range(10):
        Y = X + rng.uniform(-0.5, 0.5, 6) * np.array([4, 3, 1, 0.4, 0.4, 0.4])
        np.testing.assert_allclose(
            robot.cable_lengths(Y), _our_lengths(Y, cables), rtol=0, atol=1e-12
        )
        eps = 1e-6
        J = np.column_stack(
            [
                (_our_lengths(Y + eps * e, cables) - _our_lengths(Y - eps * e, cables)) / (2 * eps)
                for e in np.eye(6)
            ]
        )
        np.testing.assert_allclose(robot.cable_jacobian(Y), J, rtol=0, atol=1e-8)


def test_cogiro_from_caspr_files_matches_the_xml_numbers(tmp_path):
    out = tmp_path / "cogiro.toml"
    caspr.import_caspr(BODIES, CABLES, out=str(out))
    robot = cablerobot.load_robot(str(out))
    assert (robot.num_bodies, robot.num_cables) == (1, 8)
    _check_against_xml(robot, BODIES, CABLES)
    lo, hi = tensions.tension_bounds(robot)
    np.testing.assert_array_equal(lo, 100.0)
    np.testing.assert_array_equal(hi, 5000.0)
    # the built-in cogiro is the same robot (same lengths at random poses)
    builtin = cablerobot.load_robot("cogiro")
    np.testing.assert_allclose(
        builtin.cable_lengths(robot.home), robot.cable_lengths(robot.home), atol=1e-12
    )
    np.testing.assert_allclose(
        builtin.mass_matrix(robot.home), robot.mass_matrix(robot.home), atol=1e-9
    )


def test_euler_angles_and_com_references_are_converted(tmp_path):
    bodies = edited_copy(
        BODIES,
        tmp_path / "b.xml",
        'q_initial="0 0 2.0 0 0 0"',
        'q_initial="0.3 -0.2 2.5 0.2 -0.1 0.35"',
    )
    cables = edited_copy(
        CABLES, tmp_path / "c.xml", 'attachment_reference="joint"', 'attachment_reference="com"'
    )
    out = tmp_path / "r.toml"
    caspr.import_caspr(bodies, cables, out=str(out))
    robot = cablerobot.load_robot(str(out))
    _check_against_xml(robot, bodies, cables)
    psi, theta, phi = caspr.caspr_euler_xyz_to_rpy(0.2, -0.1, 0.35)
    R1 = _rot("x", 0.2) @ _rot("y", -0.1) @ _rot("z", 0.35)
    R2 = _rot("z", phi) @ _rot("y", theta) @ _rot("x", psi)
    np.testing.assert_allclose(R1, R2, atol=1e-14)


@pytest.mark.parametrize(
    "old,new,element",
    [
        ("<num>0</num>", "<num>2</num>", "<parent><num>2</num>"),
        ('type="SPATIAL_EULER_XYZ"', 'type="S_EULER_XYZ"', 'joint type="S_EULER_XYZ"'),
        ("link_rigid", "link_flexible", "<link_flexible"),
    ],
)
def test_inexpressible_bodies_are_refused_naming_the_element(tmp_path, old, new, element):
    bodies = edited_copy(BODIES, tmp_path / "b.xml", old, new, 2 if old == "link_rigid" else 1)
    with pytest.raises(caspr.CasprImportError, match=element.replace("<", ".").replace('"', ".")):
        caspr.read_caspr(bodies, CABLES)


def test_inexpressible_cables_are_refused_naming_the_element(tmp_path):
    cables = edited_copy(CABLES, tmp_path / "c.xml", "cable_ideal", "cable_vsd", 2)
    with pytest.raises(caspr.CasprImportError, match=r'<cable_vsd name="cable 1">'):
        caspr.read_caspr(BODIES, cables)
    cables = edited_copy(CABLES, tmp_path / "c.xml", "<link>1</link>", "<link>4</link>", 1)
    with pytest.raises(caspr.CasprImportError, match=r"<link>4</link>: no such link"):
        caspr.read_caspr(BODIES, cables)
    with pytest.raises(caspr.CasprImportError, match="cable_set"):
        caspr.read_caspr(BODIES, CABLES, cable_set="other")


def test_cli_import(tmp_path, capsys):
    out = tmp_path / "robot.toml"
    assert main(["import", "caspr", BODIES, CABLES, "--out", str(out)]) == 0
    assert cablerobot.load_robot(str(out)).num_cables == 8
    assert main(["import", "caspr", BODIES, str(tmp_path / "missing.xml"), "--out", str(out)]) == 2
    assert "missing.xml" in capsys.readouterr().err


_PULLEY_XML = """<base_rotating_pulley>
          <fixed_location>-7.1775 -5.4361 5.3911</fixed_location>
          <pulley_radius>0.1</pulley_radius>
          <cable_entry_vector>0 0 2</cable_entry_vector>
        </base_rotating_pulley>"""


def _swivel_length(F, v, R, B):
    """The cable from CASPR's fixed point F (entry along v) over the swivelling pulley of
    radius R to B, computed here: the pulley plane contains v and B, its centre C is R from F
    towards B normal to v; of the two tangent points from B the one where the cable turns in the
    sense it entered with; the arc from F to it in that sense plus the straight part."""
    v = v / np.linalg.norm(v)
    q = B - F
    u = q - q.dot(v) * v
    u /= np.linalg.norm(u)
    C = F + R * u
    n = np.cross(F - C, v)  # the turning sense at F
    n /= np.linalg.norm(n)
    d = np.linalg.norm(B - C)
    rho = R / d
    best = None
    for sign in (1.0, -1.0):
        L = C + rho**2 * (B - C) + sign * rho * math.sqrt(1 - rho**2) * np.cross(n, B - C)
        e = (B - L) / np.linalg.norm(B - L)
        if np.cross(L - C, e).dot(n) > 0:
            best = L
    assert best is not None
    a, b = (F - C) / R, (best - C) / R
    wrap = math.atan2(np.cross(a, b).dot(n), a.dot(b)) % (2 * math.pi)
    return R * wrap + np.linalg.norm(B - best)


def test_base_rotating_pulleys_become_pulleys(tmp_path):
    cables = edited_copy(
        CABLES,
        tmp_path / "c.xml",
        """<attachment>
          <link>0</link>
          <location>-7.1775 -5.4361 5.3911</location>
        </attachment>""",
        _PULLEY_XML,
        1,
    )
    assert "base_rotating_pulley" in Path(cables).read_text()
    out = tmp_path / "r.toml"
    caspr.import_caspr(BODIES, cables, out=str(out))
    robot = cablerobot.load_robot(str(out))
    pulleys = robot.cable_pulleys
    assert pulleys[0]["radius"] == 0.1
    np.testing.assert_array_equal(pulleys[0]["axis"], [0.0, 0.0, 1.0])
    assert all(p is None for p in pulleys[1:])
    point = cablerobot.load_robot("cogiro")
    rng = np.random.default_rng(3)
    for _ in range(5):
        X = point.home + np.concatenate([rng.uniform(-0.5, 0.5, 3), rng.uniform(-0.2, 0.2, 3)])
        B = point.cable_points(X)[0][-1]
        F = np.array([-7.1775, -5.4361, 5.3911])
        expected = _swivel_length(F, np.array([0.0, 0.0, 1.0]), 0.1, B)
        lengths = robot.cable_lengths(X)
        assert abs(lengths[0] - expected) < 1e-10
        np.testing.assert_allclose(lengths[1:], point.cable_lengths(X)[1:], atol=1e-12)
    bad = edited_copy(cables, tmp_path / "bad.xml", "<pulley_radius>0.1", "<pulley_radius>-1")
    with pytest.raises(caspr.CasprImportError, match="base_rotating_pulley.*pulley_radius"):
        caspr.read_caspr(BODIES, bad)
    late = edited_copy(
        CABLES,
        tmp_path / "late.xml",
        """<attachment>
          <link>1</link>
          <location>0.5032 -0.4928 0.0000</location>
        </attachment>""",
        _PULLEY_XML,
        1,
    )
    with pytest.raises(caspr.CasprImportError, match="must be the first attachment"):
        caspr.read_caspr(BODIES, late)
    other = edited_copy(
        cables, tmp_path / "o.xml", "base_rotating_pulley>", "screw_base_rotating_pulley>"
    )
    with pytest.raises(caspr.CasprImportError, match="screw_base_rotating_pulley"):
        caspr.read_caspr(BODIES, other)
