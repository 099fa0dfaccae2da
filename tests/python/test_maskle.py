"""Tests of the Python module (docs/python.md): the same files and scores as the CLI, the arrays,
and wrong input raising maskle.InputError with one line. Run by ctest (python_module) with
PYTHONPATH set to the module's folder and MASKLE_BIN to the build's maskle binary."""
import json
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

import maskle

SOURCE = Path(os.environ.get("MASKLE_SOURCE_DIR", Path(__file__).resolve().parents[2]))
BIN = os.environ.get("MASKLE_BIN", str(SOURCE / "build" / "maskle"))
EXAMPLES = [SOURCE / "examples" / "mh_neutral", SOURCE / "examples" / "mh_caricature"]
NEUTRAL = EXAMPLES[0]


def cli(*args):
    return subprocess.run([BIN, *map(str, args)], check=True, capture_output=True, text=True).stdout


def markers_of(case):
    return json.loads((case / "markers.json").read_text())["markers"]


@pytest.fixture(scope="module")
def neutral_rig():
    return maskle.fit(NEUTRAL / "face.glb", markers=str(NEUTRAL / "markers.json"), threads=0)


@pytest.mark.parametrize("method", ["maskle", "paper"])
@pytest.mark.parametrize("case", EXAMPLES, ids=lambda c: c.name)
def test_save_is_the_cli_file(tmp_path, case, method):
    rig = maskle.fit(str(case / "face.glb"), markers=str(case / "markers.json"), method=method)
    rig.save(tmp_path / "py.glb")
    cli("fit", "-q", "-i", case / "face.glb", "-m", case / "markers.json", "--method", method,
        "-o", tmp_path / "cli.glb")
    assert (tmp_path / "py.glb").read_bytes() == (tmp_path / "cli.glb").read_bytes()


def test_rig_arrays(neutral_rig):
    rig = neutral_rig
    names = rig.joint_names
    assert names[0] == "rest" and "jaw" in names and len(names) == len(rig.joint_parents)
    assert rig.joint_positions.shape == (len(names), 3) and rig.joint_positions.dtype == np.float64
    w = rig.weights
    assert w.dtype == np.float32 and w.shape[1] == len(names)
    assert np.all(w >= 0) and np.allclose(w.sum(axis=1), 1.0, atol=1e-6)
    assert not w.flags.writeable
    assert rig.markers == markers_of(NEUTRAL)


def test_weights_are_the_saved_skin(tmp_path, neutral_rig):
    # The saved file is the CLI's rigged face, byte for byte, and scores as a fit of this face does
    # against its gold (0.09 %, the 4-influence floor; a skin left on the root scores about 7 %).
    neutral_rig.save(tmp_path / "a.glb")
    cli("fit", "-q", "-i", NEUTRAL / "face.glb", "-m", NEUTRAL / "markers.json", "-o", tmp_path / "cli.glb")
    assert (tmp_path / "a.glb").read_bytes() == (tmp_path / "cli.glb").read_bytes()
    scores = maskle.compare(gold=NEUTRAL / "gold.glb", result=tmp_path / "a.glb")
    assert 0.0 < scores["case_mean"] < 0.2 and scores["n_vertices"] == neutral_rig.weights.shape[0]


def test_report_has_the_cli_keys(tmp_path, neutral_rig):
    cli("fit", "-q", "-i", NEUTRAL / "face.glb", "-m", NEUTRAL / "markers.json", "-o", tmp_path / "c.glb",
        "--report", tmp_path / "c.json")
    want = json.loads((tmp_path / "c.json").read_text())
    neutral_rig.save(tmp_path / "p.glb")
    got = neutral_rig.report
    assert list(got) == list(want)
    assert list(got["settings"]) == list(want["settings"])
    assert got["settings"] == want["settings"] and got["placement"] == want["placement"]
    assert got["joints"] == want["joints"] and got["warnings"] == want["warnings"]
    assert [s["name"] for s in got["stages"]] == [s["name"] for s in want["stages"]]
    assert [s["counts"] for s in got["stages"]] == [s["counts"] for s in want["stages"]]
    assert got["output"] == str(tmp_path / "p.glb")


def test_compare_is_cli_json(tmp_path):
    rig = maskle.fit(NEUTRAL / "face.glb", markers=NEUTRAL / "markers.json")
    rig.save(tmp_path / "r.glb")
    gold, result = str(NEUTRAL / "gold.glb"), str(tmp_path / "r.glb")
    want = json.loads(cli("compare", "--gold", gold, "--result", result, "--json"))
    assert maskle.compare(gold=gold, result=result) == want


def test_fit_arrays_equals_fit(neutral_rig, tmp_path):
    # The face's own positions and triangles, read straight from the file.
    positions, triangles = read_glb_mesh(NEUTRAL / "face.glb")
    for markers in (markers_of(NEUTRAL), {"markers": markers_of(NEUTRAL)}, str(NEUTRAL / "markers.json")):
        rig = maskle.fit_arrays(positions, triangles, markers=markers)
        assert rig.joint_names == neutral_rig.joint_names
        assert np.array_equal(rig.joint_positions, neutral_rig.joint_positions)
        assert np.array_equal(rig.weights, neutral_rig.weights)
    rig64 = maskle.fit_arrays(positions.astype(np.float64), triangles.astype(np.uint32), markers=markers_of(NEUTRAL))
    assert np.array_equal(rig64.weights, neutral_rig.weights)
    with pytest.raises(maskle.OutputError):
        rig.save(str(tmp_path / "never-written.glb"))


def test_markers_none_searches(neutral_rig):
    found = maskle.find_markers(NEUTRAL / "face.glb")
    assert sorted(found) == sorted(markers_of(NEUTRAL))
    search = maskle.marker_search(NEUTRAL / "face.glb")
    assert {k: v["vertex"] for k, v in search["markers"].items()} == found
    assert all(0.0 <= v["confidence"] <= 1.0 for v in search["markers"].values())
    rig = maskle.fit(NEUTRAL / "face.glb")
    assert rig.markers == found
    report = rig.report
    assert report["markers"] is None and report["marker_search"]["markers"].keys() == found.keys()
    assert [s["name"] for s in report["stages"]][:2] == ["load", "markers"]
    assert search["template"].endswith("default.glb") and search["coincidence"] > 0.9


BENTO = Path(os.environ.get("MASKLE_BENCH_DIR", SOURCE / ".." / "shared" / "bench")) / "cases" / "bento_ruth2"


@pytest.mark.skipif(not (BENTO / "face.glb").exists(), reason="bench data not found (MASKLE_BENCH_DIR)")
def test_markers_none_choose_the_bento_template():
    # No maskle: the Bento head shares maskles/bento_ruth2.glb's mesh, which finds its markers; the
    # fit keeps the default Maskle and warns (as `maskle fit` without -m).
    search = maskle.marker_search(BENTO / "face.glb")
    assert search["template"].endswith("bento_ruth2.glb") and search["shares"] == "mesh"
    given = json.loads((BENTO / "markers.json").read_text())["markers"]
    assert {k: v["vertex"] for k, v in search["markers"].items()} == given
    assert maskle.marker_search(BENTO / "face.glb", maskle=SOURCE / "maskles" / "default.glb")["template"].endswith(
        "default.glb"
    )
    report = maskle.fit(BENTO / "face.glb").report
    assert report["maskle"].endswith("default.glb")
    assert any("bento_ruth2.glb" in w for w in report["warnings"])


def read_glb_mesh(path):
    """The face's positions and triangles straight from a single-mesh .glb (no transforms)."""
    import struct

    data = Path(path).read_bytes()
    length = struct.unpack_from("<I", data, 12)[0]
    doc = json.loads(data[20:20 + length])
    binary = data[20 + length + 8:]
    prim = doc["meshes"][0]["primitives"][0]

    def accessor(i, dtype, width):
        a = doc["accessors"][i]
        view = doc["bufferViews"][a["bufferView"]]
        start = view.get("byteOffset", 0) + a.get("byteOffset", 0)
        count = a["count"] * width
        return np.frombuffer(binary, dtype=dtype, count=count, offset=start).reshape(-1, width)

    kinds = {5121: np.uint8, 5123: np.uint16, 5125: np.uint32}
    positions = accessor(prim["attributes"]["POSITION"], np.float32, 3)
    indices = accessor(prim["indices"], kinds[doc["accessors"][prim["indices"]]["componentType"]], 1)
    assert len(doc["meshes"]) == 1 and len(doc["meshes"][0]["primitives"]) == 1
    assert all("matrix" not in n and "translation" not in n for n in doc.get("nodes", []))
    return positions.copy(), indices.reshape(-1, 3).astype(np.int64)


def one_line_input_error(call):
    with pytest.raises(maskle.InputError) as e:
        call()
    text = str(e.value)
    assert text and "\n" not in text
    assert isinstance(e.value, ValueError)
    return text


def test_wrong_input_raises_input_error(tmp_path):
    face = NEUTRAL / "face.glb"
    good = markers_of(NEUTRAL)
    assert "missing.glb" in one_line_input_error(lambda: maskle.fit(tmp_path / "missing.glb", markers=good))
    one_line_input_error(lambda: maskle.fit(face, markers=str(tmp_path / "missing.json")))
    one_line_input_error(lambda: maskle.fit(face, markers=good, maskle=str(tmp_path / "missing_maskle.glb")))
    one_line_input_error(lambda: maskle.fit(face, markers={**good, "nose": 3}))
    less = dict(good)
    del less["eye_left_inner"]
    one_line_input_error(lambda: maskle.fit(face, markers=less))
    one_line_input_error(lambda: maskle.fit(face, markers={**good, "eye_left_inner": -1}))
    one_line_input_error(lambda: maskle.fit(face, markers={**good, "eye_left_inner": 10 ** 9}))
    one_line_input_error(lambda: maskle.fit(face, markers={**good, "eye_left_inner": 1.5}))
    one_line_input_error(lambda: maskle.fit(face, markers={**good, "eye_left_inner": "x"}))
    one_line_input_error(lambda: maskle.fit(face, markers={**good, "eye_left_inner": [1]}))
    one_line_input_error(lambda: maskle.fit(face, markers={1: 2}))
    one_line_input_error(lambda: maskle.fit(face, markers=good, method="fast"))
    one_line_input_error(lambda: maskle.fit(face, markers=good, threads=-1))
    one_line_input_error(lambda: maskle.fit(12, markers=good))
    not_gltf = tmp_path / "face.glb"
    not_gltf.write_text("not a glTF")
    one_line_input_error(lambda: maskle.fit(not_gltf, markers=good))
    one_line_input_error(lambda: maskle.find_markers(tmp_path / "missing.glb"))
    one_line_input_error(lambda: maskle.compare(gold=tmp_path / "missing.glb", result=face))
    one_line_input_error(lambda: maskle.compare(gold=NEUTRAL / "gold.glb", result=EXAMPLES[1] / "gold.glb"))


def test_wrong_arrays_raise_input_error():
    positions, triangles = read_glb_mesh(NEUTRAL / "face.glb")
    good = markers_of(NEUTRAL)
    fa = maskle.fit_arrays
    one_line_input_error(lambda: fa(positions[:, :2], triangles, markers=good))
    one_line_input_error(lambda: fa(positions.ravel(), triangles, markers=good))
    one_line_input_error(lambda: fa(positions, triangles[:, :2], markers=good))
    one_line_input_error(lambda: fa(positions.astype(np.int32), triangles, markers=good))
    one_line_input_error(lambda: fa(positions, triangles.astype(np.float32), markers=good))
    one_line_input_error(lambda: fa(positions.astype(object), triangles, markers=good))
    one_line_input_error(lambda: fa("positions", triangles, markers=good))
    nan = positions.copy()
    nan[7, 1] = np.nan
    assert "vertex 7" in one_line_input_error(lambda: fa(nan, triangles, markers=good))
    inf = positions.copy()
    inf[0, 0] = np.inf
    one_line_input_error(lambda: fa(inf, triangles, markers=good))
    for bad in (len(positions), -1):
        t = triangles.copy()
        t[3, 2] = bad
        assert "triangle 3" in one_line_input_error(lambda: fa(positions, t, markers=good))
    big = triangles.astype(np.uint64)
    big[0, 0] = np.uint64(2 ** 63 + 5)
    one_line_input_error(lambda: fa(positions, big, markers=good))
    one_line_input_error(lambda: fa(positions, triangles[:0], markers=good))
    one_line_input_error(lambda: fa(positions[:2], triangles, markers=good))
    one_line_input_error(lambda: fa(positions, triangles, markers={**good, "eye_left_inner": len(positions)}))


def test_fit_error_is_not_input_error():
    # A sphere has no face: the automatic search refuses it (exit code 3 in the CLI).
    u, v = np.meshgrid(np.linspace(0.1, np.pi - 0.1, 30), np.linspace(0, 2 * np.pi, 40, endpoint=False))
    pts = np.stack([np.sin(u) * np.cos(v), np.sin(u) * np.sin(v), np.cos(u)], axis=-1).reshape(-1, 3) * 0.1
    rows, cols = u.shape
    tris = []
    for r in range(rows):
        for c in range(cols - 1):
            a, b = r * cols + c, ((r + 1) % rows) * cols + c
            tris += [(a, b, a + 1), (a + 1, b, b + 1)]
    with pytest.raises(maskle.FitError) as e:
        maskle.fit_arrays(pts, np.array(tris), markers=None)
    assert "\n" not in str(e.value) and not isinstance(e.value, ValueError)


def test_help_and_errors_types():
    assert "markers" in maskle.fit.__doc__ and "InputError" in maskle.fit.__doc__
    assert issubclass(maskle.InputError, ValueError)
    assert issubclass(maskle.OutputError, OSError)
    assert issubclass(maskle.FitError, Exception) and not issubclass(maskle.FitError, ValueError)


def test_output_error(neutral_rig, tmp_path):
    with pytest.raises(maskle.OutputError) as e:
        neutral_rig.save(tmp_path / "no" / "such" / "dir" / "out.glb")
    assert "\n" not in str(e.value)
    with pytest.raises(maskle.InputError):
        neutral_rig.save(NEUTRAL / "face.glb")
    # A .gltf face whose buffer a .gltf output's .bin would overwrite: refused, the buffer kept.
    neutral_rig.save(tmp_path / "in.gltf")
    (tmp_path / "in.bin").rename(tmp_path / "shared.bin")
    text = (tmp_path / "in.gltf").read_text()
    (tmp_path / "in.gltf").write_text(text.replace('"in.bin"', '"shared.bin"'))
    rig = maskle.fit(tmp_path / "in.gltf", markers=NEUTRAL / "markers.json")
    before = (tmp_path / "shared.bin").read_bytes()
    with pytest.raises(maskle.InputError) as e:
        rig.save(tmp_path / "shared.gltf")
    assert "shared.bin" in str(e.value) and not (tmp_path / "shared.gltf").exists()
    assert (tmp_path / "shared.bin").read_bytes() == before


def bake_carrying(tmp_path, name, *flags):
    """The neutral head's Maskle baked with the given --fit-* flags, and without: two paths."""
    for out, extra in ((name, flags), ("plain.glb", ())):
        cli("bake", "--gold", NEUTRAL / "gold.glb", "-m", NEUTRAL / "markers.json", *extra, "-o", tmp_path / out)
    return tmp_path / name, tmp_path / "plain.glb"


def test_maskle_carried_smoothing_and_its_override(tmp_path):
    # A Maskle baked with --fit-smooth 3 smooths its fits three times unless smooth= is given.
    car = EXAMPLES[1]
    bake_carrying(tmp_path, "smooth3.glb", "--fit-smooth", "3")
    markers = str(car / "markers.json")
    carried = maskle.fit(car / "face.glb", markers=markers, maskle=tmp_path / "smooth3.glb")
    flagged = maskle.fit(car / "face.glb", markers=markers, maskle=tmp_path / "plain.glb", smooth=3)
    overridden = maskle.fit(car / "face.glb", markers=markers, maskle=tmp_path / "smooth3.glb", smooth=0)
    plain = maskle.fit(car / "face.glb", markers=markers, maskle=tmp_path / "plain.glb")
    assert carried.report["settings"]["smoothing"]["iterations"] == 3
    assert overridden.report["settings"]["smoothing"]["iterations"] == 0
    assert np.array_equal(carried.weights, flagged.weights)
    assert np.array_equal(overridden.weights, plain.weights)
    assert not np.array_equal(carried.weights, plain.weights)
    positions, triangles = read_glb_mesh(car / "face.glb")
    arrays = maskle.fit_arrays(positions, triangles, markers=markers_of(car), maskle=tmp_path / "smooth3.glb")
    assert arrays.report["settings"]["smoothing"]["iterations"] == 3


def test_one_to_one_overrides_the_carried_setting(tmp_path):
    # A Maskle baked with --fit-one-to-one off registers without the rule unless one_to_one= is
    # given; one_to_one=False on the plain Maskle gives the carried Maskle's weights.
    car = EXAMPLES[1]
    bake_carrying(tmp_path, "off.glb", "--fit-one-to-one", "off")
    markers = str(car / "markers.json")
    carried = maskle.fit(car / "face.glb", markers=markers, maskle=tmp_path / "off.glb")
    flagged = maskle.fit(car / "face.glb", markers=markers, maskle=tmp_path / "plain.glb", one_to_one=False)
    overridden = maskle.fit(car / "face.glb", markers=markers, maskle=tmp_path / "off.glb", one_to_one=True)
    plain = maskle.fit(car / "face.glb", markers=markers, maskle=tmp_path / "plain.glb")
    assert carried.report["settings"]["registration_one_to_one"] is False
    assert overridden.report["settings"]["registration_one_to_one"] is True
    assert np.array_equal(carried.weights, flagged.weights)
    assert np.array_equal(overridden.weights, plain.weights)
    assert not np.array_equal(carried.weights, plain.weights)
    positions, triangles = read_glb_mesh(car / "face.glb")
    arrays = maskle.fit_arrays(positions, triangles, markers=markers_of(car), maskle=tmp_path / "plain.glb",
                               one_to_one=False)
    assert arrays.report["settings"]["registration_one_to_one"] is False
    assert np.array_equal(arrays.fitted_maskle, flagged.fitted_maskle)


def test_fitted_maskle_lies_on_the_face():
    # The fitted Maskle: one row per Maskle vertex, on the face it was fitted to (most vertices
    # within a small fraction of the face size of a face vertex), and not the unfitted Maskle.
    car = EXAMPLES[1]
    rig = maskle.fit(car / "face.glb", markers=str(car / "markers.json"))
    load = [s for s in rig.report["stages"] if s["name"] == "load"][0]["counts"]
    fitted = rig.fitted_maskle
    assert fitted.shape == (int(load["maskle_vertices"]), 3) and fitted.dtype == np.float64
    assert np.isfinite(fitted).all()
    positions, _ = read_glb_mesh(car / "face.glb")
    size = rig.report["placement"]["face_size"]
    nearest = np.array([np.sqrt(((positions - p) ** 2).sum(1).min()) for p in fitted])
    assert np.median(nearest) < 0.02 * size, np.median(nearest) / size
    other = maskle.fit(NEUTRAL / "face.glb", markers=str(NEUTRAL / "markers.json"))
    assert np.abs(other.fitted_maskle - fitted).max() > 0.1 * size, "each face gets its own fit"


def test_maskle_carried_radius_and_smooth_replacing_it(tmp_path):
    # A Maskle baked with --fit-smooth-radius smooths to that radius (iterations resolved on the
    # face, in the smoothing stage's counts); smooth=N replaces the radius with N iterations.
    car = EXAMPLES[1]
    bake_carrying(tmp_path, "radius.glb", "--fit-smooth-radius", "0.1")
    markers = str(car / "markers.json")
    carried = maskle.fit(car / "face.glb", markers=markers, maskle=tmp_path / "radius.glb")
    stage = [s for s in carried.report["stages"] if s["name"] == "smoothing"][0]["counts"]
    n = int(stage["iterations"])
    assert n > 0 and carried.report["settings"]["smoothing"]["radius"] == 0.1
    same = maskle.fit(car / "face.glb", markers=markers, maskle=tmp_path / "plain.glb", smooth=n)
    assert np.array_equal(carried.weights, same.weights), "the radius is its resolved iterations"
    replaced = maskle.fit(car / "face.glb", markers=markers, maskle=tmp_path / "radius.glb", smooth=0)
    plain = maskle.fit(car / "face.glb", markers=markers, maskle=tmp_path / "plain.glb")
    assert "radius" not in replaced.report["settings"]["smoothing"]
    assert np.array_equal(replaced.weights, plain.weights)


def test_correspondence_bench_on_the_examples():
    # bench/correspondence.py on the bundled examples (all of the neutral head's mesh): the neutral
    # head, which the default Maskle is cut from, is fitted to within a fraction of a millimetre of
    # the true correspondence, the other heads are not (the registration's sliding it measures).
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(filter(None, [os.path.dirname(maskle.__file__),
                                                                    os.environ.get("PYTHONPATH")])))
    out = subprocess.run(["/usr/bin/python3", str(SOURCE / "bench" / "correspondence.py"), "--cases",
                          str(SOURCE / "examples"), "--grid", "mh_caricature"],
                         check=True, capture_output=True, text=True, env=env).stdout
    rows = {}
    for line in out.splitlines():
        cells = [c.strip() for c in line.strip("|").split("|")]
        if len(cells) == 11 and cells[0].startswith("mh_"):
            rows[cells[0]] = [float(c) for c in cells[1:]]
    assert sorted(rows) == ["mh_asian_male_old", "mh_caricature", "mh_neutral", "mh_pursed_lips"], out
    mean, mm, unmatched = rows["mh_neutral"][0], rows["mh_neutral"][1], rows["mh_neutral"][-1]
    assert mean < 0.2 and mm < 0.2 and unmatched == 0, rows["mh_neutral"]
    for face in ("mh_asian_male_old", "mh_caricature", "mh_pursed_lips"):
        assert rows[face][0] > 5 * mean, (face, rows[face])
    assert "mh_caricature: mean error of front-facing" in out
