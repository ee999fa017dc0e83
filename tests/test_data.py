from __future__ import annotations

import csv
import importlib.util
import json
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from labkit.data import data_roots, dataset_path, list_datasets

ROOT = Path(__file__).resolve().parents[1]


def _converter():
    path = ROOT / "scripts" / "convert_bsc5.py"
    spec = importlib.util.spec_from_file_location("convert_bsc5", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_list_and_find():
    names = list_datasets()
    assert {"opencv_stereo_chessboard", "bsc5"} <= set(names)
    for name in names:
        path = dataset_path(name)
        assert path.is_dir() and (path / "PROVENANCE.md").is_file()
    assert all(root.is_dir() for root in data_roots())


def test_unknown_name_lists_the_sets():
    with pytest.raises(ValueError, match=r"named 'stars'; available: bsc5, opencv_stereo"):
        dataset_path("stars")
    with pytest.raises(TypeError, match="name"):
        dataset_path(5)


def test_opencv_set_contents():
    folder = dataset_path("opencv_stereo_chessboard")
    left = sorted(p.name for p in folder.glob("left*.jpg"))
    right = sorted(p.name for p in folder.glob("right*.jpg"))
    assert len(left) == len(right) == 13 and "left10.jpg" not in left
    assert (folder / "debian_copyright_opencv-doc.txt").is_file()


def test_bsc5_csv():
    path = dataset_path("bsc5") / "bsc5.csv"
    with path.open(encoding="utf-8", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 9096
    assert list(rows[0]) == [
        "hr",
        "name",
        "bayer",
        "flamsteed",
        "constellation",
        "ra_deg",
        "dec_deg",
        "vmag",
        "temp_k",
    ]
    sirius = next(r for r in rows if r["name"] == "Sirius")
    # "06h 45m 08.9s", "-16° 42′ 58″" in the source
    assert float(sirius["ra_deg"]) == pytest.approx(15 * (6 + 45 / 60 + 8.9 / 3600), abs=1e-6)
    assert float(sirius["dec_deg"]) == pytest.approx(-(16 + 42 / 60 + 58 / 3600), abs=1e-6)
    assert sirius["bayer"] == "α" and sirius["constellation"] == "CMa"
    assert float(sirius["vmag"]) == -1.46
    ra = [float(r["ra_deg"]) for r in rows]
    dec = [float(r["dec_deg"]) for r in rows]
    assert 0 <= min(ra) and max(ra) < 360 and -90 <= min(dec) and max(dec) <= 90
    assert [int(r["hr"]) for r in rows] == sorted(int(r["hr"]) for r in rows)


def test_bsc5_csv_is_up_to_date():
    conv = _converter()
    records = json.loads((dataset_path("bsc5") / "bsc5-short.json").read_text(encoding="utf-8"))
    expected = conv.convert(records)
    assert (dataset_path("bsc5") / "bsc5.csv").read_text(encoding="utf-8") == expected


def test_sexagesimal_parsing():
    conv = _converter()
    assert conv.dec_deg_from_string("-00° 30′ 11″") == pytest.approx(-(30 / 60 + 11 / 3600))
    assert conv.dec_deg_from_string("+89° 15′ 51″") == pytest.approx(89 + 15 / 60 + 51 / 3600)
    assert conv.ra_deg_from_string("23h 59m 59.9s") == pytest.approx(15 * (24 - 0.1 / 3600))
    with pytest.raises(ValueError, match="right ascension"):
        conv.ra_deg_from_string("25h 00m 00.0s")
    with pytest.raises(ValueError, match="declination"):
        conv.dec_deg_from_string("16 42 58")


@pytest.mark.slow
def test_wheel_ships_data_and_labs(tmp_path):
    """Build a wheel, install it into a fresh venv and find the data from there."""
    pip = [sys.executable, "-m", "pip"]
    wheel_dir = tmp_path / "wheel"
    subprocess.run(
        [*pip, "wheel", "--no-deps", "-q", "-w", str(wheel_dir), str(ROOT)], check=True, timeout=600
    )
    (wheel,) = wheel_dir.glob("labkit-*.whl")
    names = zipfile.ZipFile(wheel).namelist()
    assert "labkit/_data/bsc5/bsc5.csv" in names
    assert "labkit/_data/opencv_stereo_chessboard/left01.jpg" in names
    assert any(n.startswith("labkit/_labs/") and n.endswith(".ipynb") for n in names)
    assert not any(n.startswith("data/") or n.startswith("labs/") for n in names)
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True, timeout=300)
    py = venv / ("Scripts" if sys.platform == "win32" else "bin") / "python"
    subprocess.run(
        [str(py), "-m", "pip", "install", "-q", "--no-deps", str(wheel)], check=True, timeout=300
    )
    code = (
        "from labkit.data import dataset_path, list_datasets; import json; "
        "print(json.dumps([list_datasets(), str(dataset_path('bsc5'))]))"
    )
    out = subprocess.run(
        [str(py), "-c", code], check=True, capture_output=True, text=True, cwd=tmp_path, timeout=120
    ).stdout
    sets, bsc5 = json.loads(out)
    assert {"bsc5", "opencv_stereo_chessboard"} <= set(sets)
    assert Path(bsc5).is_relative_to(venv) and (Path(bsc5) / "bsc5.csv").is_file()
    # `labkit lab` from the wheel copies the notebooks and data into the student's folder
    labs = tmp_path / "my-labs"
    cmd = [str(py), "-m", "labkit.cli", "lab", "--dir", str(labs), "--no-launch"]
    out = subprocess.run(
        cmd, check=True, capture_output=True, text=True, cwd=tmp_path, timeout=120
    ).stdout
    assert "jupyterlab" in out and str(labs) in out
    assert list(labs.glob("*.ipynb")) and (labs / "data" / "bsc5" / "bsc5.csv").is_file()
    shutil.rmtree(venv)
