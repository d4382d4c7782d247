"""A bridge key file's ``[[key]]`` frames: the first and last frames are the two clips'
poses (fixed by the build), so a key there, a key outside the bridge or a channel keyed
twice at one frame is a located AssetError naming the file and the key, not scipy's
"x must be strictly increasing" traceback from the interpolator."""
from __future__ import annotations

import shutil

import pytest

from sequencer.authoring.bridge import build_bridge
from sequencer.authoring.build import KEYS_DIR, build_all
from sequencer.core.clip import load_clip
from sequencer.core.errors import AssetError
from sequencer.core.files import read_toml
from sequencer.core.skeleton import ASSETS_DIR, load_skeleton

NAME = "standup.to.toprock"          # 8 frames, standup f24 -> toprock f0
WHERE = f"assets/clips/keys/{NAME}.toml"


@pytest.fixture(scope="module")
def sk():
    return load_skeleton()


@pytest.fixture(scope="module")
def clips(sk):
    built = ASSETS_DIR / "clips" / "built"
    return {c: load_clip(built / f"{c}.npz", len(sk.names)) for c in ("standup", "toprock")}


def _spec(*keys):
    spec = read_toml(KEYS_DIR / f"{NAME}.toml", "key file")
    return {**spec, "fps": 30.0, "key": list(keys)}


@pytest.mark.parametrize("frame, says", [(0, "first frame is the 'from' clip's pose ('standup')"),
                                         (8, "last frame is the 'to' clip's pose ('toprock')")])
def test_a_key_on_an_end_frame_is_refused_naming_the_file_and_the_key(sk, clips, frame, says):
    spec = _spec({"frame": 3, "spine_2": [5, 0, 0]}, {"frame": frame, "spine_2": [10, 0, 0]})
    with pytest.raises(AssetError) as e:
        build_bridge(NAME, spec, sk, clips, WHERE)
    msg = str(e.value)
    assert msg.startswith(f"{WHERE}: [[key]] 2 at frame {frame}: ")
    assert says in msg and "cannot be keyed" in msg and "key frames 1-7" in msg


@pytest.mark.parametrize("key, says", [
    ({"frame": -2, "root": [0, 0.1, 0]}, "[[key]] 1 at frame -2: outside the bridge"),
    ({"frame": 9.5, "root": [0, 0.1, 0]}, "[[key]] 1 at frame 9.5: outside the bridge"),
    ({"frame": "4", "root": [0, 0.1, 0]}, "[[key]] 1: frame must be a number, got '4'"),
    ({"root": [0, 0.1, 0]}, "[[key]] 1: needs a frame = f"),
    ({"frame": 0, "blend": 0.2}, "[[key]] 1 at frame 0: the first frame"),
])
def test_keys_outside_the_bridge_or_without_a_frame_are_refused(sk, clips, key, says):
    with pytest.raises(AssetError, match=None) as e:
        build_bridge(NAME, _spec(key), sk, clips, WHERE)
    assert str(e.value).startswith(f"{WHERE}: ") and says in str(e.value)


def test_a_channel_keyed_twice_at_one_frame_is_refused(sk, clips):
    spec = _spec({"frame": 4, "spine_2": [5, 0, 0]}, {"frame": 4, "spine_2": [8, 0, 0]})
    with pytest.raises(AssetError) as e:
        build_bridge(NAME, spec, sk, clips, WHERE)
    assert f"{WHERE}: [[key]] 2 at frame 4: spine_2 is keyed at this frame already (key 1)" in str(e.value)


def test_inner_keys_still_build_and_change_the_bridge(sk, clips):
    plain = build_bridge(NAME, _spec(), sk, clips, WHERE)
    keyed = build_bridge(NAME, _spec({"frame": 4, "spine_2": [20, 0, 0]},
                                     {"frame": 4, "absolute": True, "spine_3": [0, 0, 0]}), sk, clips, WHERE)
    assert keyed.rotations.shape == plain.rotations.shape == (9, len(sk.names), 4)
    j = sk.index("spine_2")
    assert abs(keyed.rotations[4, j] - plain.rotations[4, j]).max() > 0.05
    assert (keyed.rotations[0] == plain.rotations[0]).all()      # the ends are the clips' poses


def test_build_all_names_the_real_key_file(tmp_path):
    keys = tmp_path / "keys"
    shutil.copytree(KEYS_DIR, keys)
    path = keys / f"{NAME}.toml"
    path.write_text(path.read_text() + "\n[[key]]\nframe = 0\nspine_2 = [10, 0, 0]\n")
    with pytest.raises(AssetError) as e:
        build_all(keys_dir=keys, only={NAME})
    assert str(e.value).startswith(f"{path}: [[key]] 1 at frame 0: the first frame is the 'from' clip's pose")
