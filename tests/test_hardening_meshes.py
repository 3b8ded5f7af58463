"""Issue 11, mesh files: OBJ and PLY load out of the box and quietly, and every bad file is one
clear `MeshFileError` (`vpasm.scene.meshes.read_mesh_file`) or one scene error line."""

from __future__ import annotations

import copy
import re
from pathlib import Path

import numpy as np
import pytest

from vpasm.scene.files import SceneError, scene_from_dict
from vpasm.scene.meshes import MeshFileError, read_mesh_file

ROOT = Path(__file__).resolve().parent.parent
SCENE = {"program": str(ROOT / "programs" / "lecture_lighting.vp"), "layout": "lecture"}

# A unit square in z = 0 as two counter-clockwise triangles, no normals in the file.
SQUARE_OBJ = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3\nf 1 3 4\n"
SQUARE_PLY = ("ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\n"
              "property float z\nelement face 2\nproperty list uchar int vertex_indices\n"
              "end_header\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n3 0 1 2\n3 0 2 3\n")


def _scene_with(tmp_path: Path, path: str) -> object:
    return scene_from_dict({**copy.deepcopy(SCENE), "mesh": {"kind": "file", "path": path}},
                           "scene.toml", tmp_path)


@pytest.mark.parametrize(("name", "text"), [("square.obj", SQUARE_OBJ),
                                            ("square.ply", SQUARE_PLY)])
def test_mesh_file_obj_and_ply_load_quietly(tmp_path: Path, capfd: pytest.CaptureFixture[str],
                                            name: str, text: str) -> None:
    """Issue 11: an OBJ or PLY without normals printed trimesh's 'unable to use sparse matrix'
    and a ModuleNotFoundError traceback (scipy); now the normals come out and nothing is
    printed."""
    (tmp_path / name).write_text(text)
    mesh, colors = read_mesh_file(tmp_path / name)
    assert mesh.vertex_count == 4 and mesh.triangle_count == 2 and colors is None
    np.testing.assert_allclose(mesh.normals, np.tile([0.0, 0.0, 1.0], (4, 1)), atol=1e-6)
    scene = _scene_with(tmp_path, name)
    assert scene.objects[0].mesh.triangle_count == 2  # type: ignore[attr-defined]
    captured = capfd.readouterr()
    assert captured.err == "" and captured.out == ""


def test_mesh_file_binary_obj_is_a_clear_error(tmp_path: Path) -> None:
    """Issue 11: a binary .obj said "No module named 'charset_normalizer'"."""
    (tmp_path / "bin.obj").write_bytes(b"v 0 0 0\x00\xff\xfe\x01binary")
    with pytest.raises(MeshFileError, match=r"bin\.obj: binary data \(a NUL byte at offset 7\)"
                       r", but an OBJ file is text"):
        read_mesh_file(tmp_path / "bin.obj")


def test_mesh_file_obj_in_latin1_reads(tmp_path: Path) -> None:
    """A comment in latin-1 (not UTF-8) does not stop an OBJ: its syntax is ASCII."""
    (tmp_path / "l1.obj").write_bytes(b"# caf\xe9\n" + SQUARE_OBJ.encode())
    assert read_mesh_file(tmp_path / "l1.obj")[0].triangle_count == 2


def test_mesh_file_bad_ply_names_what_is_missing(tmp_path: Path) -> None:
    """Issue 11: a PLY without an x property said just 'x'."""
    (tmp_path / "bad.ply").write_text(SQUARE_PLY.replace("property float x\n", "")
                                      .replace("0 0 0\n1 0 0\n1 1 0\n0 1 0",
                                               "0 0\n0 0\n1 0\n1 0"))
    with pytest.raises(MeshFileError, match=r"bad\.ply: not a readable PLY mesh \(no 'x' in "
                       "the file"):
        read_mesh_file(tmp_path / "bad.ply")


def test_mesh_file_folder_as_path(tmp_path: Path) -> None:
    """Issue 11: a folder given as the path said 'no such file'."""
    (tmp_path / "d.obj").mkdir()
    with pytest.raises(MeshFileError, match=r"d\.obj is a folder, not a mesh file"):
        read_mesh_file(tmp_path / "d.obj")
    with pytest.raises(MeshFileError, match=r"nope\.obj: no such file"):
        read_mesh_file(tmp_path / "nope.obj")


@pytest.mark.parametrize("bad", ["nan", "inf", "1e39"])
def test_mesh_file_obj_with_nan_vertex_is_refused(tmp_path: Path, bad: str) -> None:
    """Issue 11: an OBJ with a NaN vertex was accepted. Infinite ones, and finite ones beyond
    float32 (they would become Inf), are refused the same way, naming the vertex."""
    (tmp_path / "nan.obj").write_text(SQUARE_OBJ.replace("v 1 0 0", f"v {bad} 0 0"))
    with pytest.raises(MeshFileError, match=r"nan\.obj: vertex 1 is "
                       + re.escape(f"({float(bad):g}, 0, 0); coordinates must be finite")):
        read_mesh_file(tmp_path / "nan.obj")
    with pytest.raises(SceneError, match=r"\[mesh\]\.path: .*vertex 1 is"):
        _scene_with(tmp_path, "nan.obj")


@pytest.mark.parametrize(("name", "data", "message"), [
    ("empty.obj", b"", "holds no triangles"),
    ("points.obj", b"v 0 0 0\nv 1 0 0\n", "holds no triangles"),
    ("face.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n", "a face refers to a vertex"),
    ("word.obj", b"v 0 0 x\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", "not a readable OBJ mesh"),
    ("short.ply", b"ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\n"
                  b"property float y\nproperty float z\nend_header\n\x00\x00",
     "not a readable PLY mesh"),
    ("mesh.dae", b"<xml/>", "unknown mesh format '.dae'"),
])
def test_mesh_file_every_bad_file_is_one_error(tmp_path: Path, name: str, data: bytes,
                                               message: str) -> None:
    (tmp_path / name).write_bytes(data)
    with pytest.raises(MeshFileError) as info:
        read_mesh_file(tmp_path / name, name=repr(name))
    text = str(info.value)
    assert text.startswith(repr(name)) and message in text and "\n" not in text


def test_readme_none_layout_scene_loads(tmp_path: Path) -> None:
    """Issue 11: the README did not document [constants], [[track]], the none layout or
    [mesh] path. Its example of all four loads and does what it says."""
    import tomllib

    readme = (ROOT / "README.md").read_text()
    block = next(b for b in re.findall(r"```toml\n(.*?)```", readme, re.S)
                 if 'layout = "none"' in b)
    data = tomllib.loads(block)
    assert data["program"] == "../../programs/transform_divide.vp"
    (tmp_path / "bunny.obj").write_text(SQUARE_OBJ)  # its mesh, beside the scene file
    data["program"] = str(ROOT / "programs" / "transform_divide.vp")
    scene = scene_from_dict(data, "readme.toml", tmp_path)
    obj = scene.objects[0]
    assert obj.mesh.vertex_count == 4
    c = scene.constants(obj)
    assert c[40].tolist() == [0.5, 0.5, 0.5, 1.0]
    mvp = scene.projection @ scene.view @ obj.model
    np.testing.assert_allclose(c[20:24], mvp, rtol=1e-6, atol=1e-7)  # rows c[20..23]
    hpos = scene.run(obj)["HPOS"]
    expected = np.c_[obj.mesh.positions, np.ones(4)] @ mvp.T
    np.testing.assert_allclose(hpos, expected, rtol=1e-5, atol=1e-6)
