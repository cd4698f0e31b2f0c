"""covray.write_exr: layer and channel names, f32 data, colour-space and units attributes,
metadata, and clear errors; read back with OpenImageIO (what Nuke/oiiotool users see)."""

from __future__ import annotations

import numpy as np
import OpenImageIO as oiio
import pytest

import covray


def read(path):
    inp = oiio.ImageInput.open(str(path))
    spec = inp.spec()
    px = inp.read_image(format="float")
    inp.close()
    return spec, np.asarray(px)


def test_layers_round_trip_with_dotted_names_and_attributes(tmp_path):
    rng = np.random.default_rng(1)
    beauty = rng.random((6, 5, 4), dtype=np.float32)
    fp = rng.random((6, 5, 3), dtype=np.float32)
    mask = rng.random((6, 5))  # float64 and 2-D: converted, one channel
    covray.write_exr(
        tmp_path / "a.exr", {"beauty": beauty, "footprint0": fp, "mask": mask}, {"covray/spp": 64}
    )
    spec, px = read(tmp_path / "a.exr")
    names = list(spec.channelnames)
    assert set(names) == {
        "R",
        "G",
        "B",
        "A",
        "footprint0.major",
        "footprint0.minor",
        "footprint0.angle",
        "mask.X",
    }
    assert all(f == oiio.FLOAT for f in spec.channelformats) or spec.format == oiio.FLOAT
    for c, ch in enumerate("RGBA"):
        assert np.array_equal(px[..., names.index(ch)], beauty[..., c])
    for c, ch in enumerate(("major", "minor", "angle")):
        assert np.array_equal(px[..., names.index(f"footprint0.{ch}")], fp[..., c])
    assert np.allclose(px[..., names.index("mask.X")], mask.astype(np.float32))
    assert spec.getattribute("covray/beauty/colorspace") == "lin_rec709"
    assert spec.getattribute("covray/footprint0/colorspace") == "raw"
    assert "radians" in spec.getattribute("covray/footprint0/units")
    assert spec.getattribute("covray/spp") == "64"
    assert spec.getattribute("covray/version") == covray.__version__


def test_every_layer_can_be_prefixed_and_channels_named(tmp_path):
    img = np.zeros((2, 3, 2), np.float32)
    covray.write_exr(
        tmp_path / "b.exr",
        {"beauty": np.ones((2, 3, 3)), "motion": img},
        channels={"motion": ["u", "v"]},
        default_layer=None,
    )
    spec, _ = read(tmp_path / "b.exr")
    assert set(spec.channelnames) == {"beauty.R", "beauty.G", "beauty.B", "motion.u", "motion.v"}


def test_render_result_layers_write_unchanged(tmp_path, plane_dict):
    r = covray.render(covray.Scene.from_dict(plane_dict), spp=1)
    covray.write_exr(tmp_path / "c.exr", r.layers)
    r.write_exr(tmp_path / "d.exr")
    (sc, pc), (sd, pd) = read(tmp_path / "c.exr"), read(tmp_path / "d.exr")
    assert list(sc.channelnames) == list(sd.channelnames)
    assert np.array_equal(pc, pd)


@pytest.mark.parametrize(
    ("images", "kw", "exc", "words"),
    [
        ({}, {}, ValueError, "images is empty"),
        ({"x": np.zeros((2, 2, 5))}, {}, ValueError, "5 channels"),
        ({"a": np.zeros((2, 2)), "b": np.zeros((3, 2))}, {}, ValueError, "same size"),
        ({"a.b": np.zeros((2, 2))}, {}, ValueError, "contain no '.'"),
        ({"depth": np.zeros((2, 2, 2))}, {}, ValueError, "name them with channels"),
        ({"x": np.zeros((2, 2, 2))}, {"channels": {"x": ["a"]}}, ValueError, "names 1"),
        ({"x": np.zeros(4)}, {}, ValueError, "shape"),
        ({"x": "nope"}, {}, TypeError, "image x"),
        ({"x": np.zeros((2, 2))}, {"metadata": {"channels": "1"}}, ValueError, "sets itself"),
    ],
)
def test_bad_arguments_are_clear_errors(tmp_path, images, kw, exc, words):
    with pytest.raises(exc, match=words):
        covray.write_exr(tmp_path / "e.exr", images, **kw)
    assert not (tmp_path / "e.exr").exists()


def test_unwritable_path_is_a_file_error(tmp_path):
    with pytest.raises(covray.FileError) as e:
        covray.write_exr(tmp_path / "no" / "dir" / "f.exr", {"beauty": np.zeros((2, 2, 4))})
    assert "f.exr" in str(e.value)
