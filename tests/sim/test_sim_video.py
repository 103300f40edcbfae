"""Offscreen video: an mp4 that decodes with the expected frame count, a contact sheet, and clear errors."""
import pytest

from lang2ltl.actions import Action
from lang2ltl.errors import BadInput
from lang2ltl.world import parse_world
from sim.session import SimConfig, SimSession
from sim.video import RenderUnavailable, VideoConfig, count_frames, make_renderer

pytestmark = pytest.mark.sim

WORLD = {"objects": [
    {"id": "r1", "type": "cube", "color": "red", "position": [-0.05, 0.20, 0.02]},
    {"id": "left_bin", "type": "bin", "position": [-0.10, 0.45, 0.0]},
]}


def test_video_decodes_with_the_expected_frame_count(tmp_path):
    video = VideoConfig(str(tmp_path / "ep.mp4"), width=96, height=72, fps=5, render_every=4,
                        contact_sheet=str(tmp_path / "sheet.png"))
    with SimSession(parse_world(WORLD), SimConfig(seed=0, video=video)) as sim:
        sim.idle(1000)                                  # 20 control steps: frames at steps 0, 4, ..., 16
        res = sim.execute(Action("home", "left"))       # already home: one key frame, no steps
        assert res.ok
        recorded_before_close = sim.video.frames
    expected = 1 + 5 + 1 + 1                            # start + 5 periodic + key frame + end
    assert recorded_before_close + 1 == expected
    assert count_frames(str(tmp_path / "ep.mp4")) == expected
    from PIL import Image
    with Image.open(tmp_path / "sheet.png") as img:
        assert img.size[0] >= 96 and img.size[1] >= 72
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no temporary files left


def test_video_path_in_a_missing_directory_fails_before_the_scene_is_built(tmp_path):
    video = VideoConfig(str(tmp_path / "nope" / "ep.mp4"))
    with pytest.raises(BadInput, match="does not exist"):
        SimSession(parse_world(WORLD), SimConfig(video=video))


def test_unknown_camera_and_bad_size_are_bad_input(tmp_path):
    with pytest.raises(BadInput, match="even"):
        VideoConfig(str(tmp_path / "a.mp4"), width=95).check()
    with pytest.raises(BadInput, match="unknown camera 'top'"):
        SimSession(parse_world(WORLD), SimConfig(video=VideoConfig(str(tmp_path / "a.mp4"), camera="top")))


def test_no_gl_backend_gives_the_osmesa_install_hint(monkeypatch):
    import mujoco

    class Broken:
        def __init__(self, *a, **k):
            raise RuntimeError("gladLoadGL error")

    model = mujoco.MjModel.from_xml_string("<mujoco><worldbody><geom size='0.1'/></worldbody></mujoco>")
    make_renderer(model, 32, 32).close()                # the real backend works here
    monkeypatch.setattr(mujoco, "Renderer", Broken)
    with pytest.raises(RenderUnavailable) as info:
        make_renderer(model, 32, 32)
    msg = str(info.value)
    assert "apt-get install libosmesa6" in msg and "MUJOCO_GL" in msg and "\n" not in msg
    assert info.value.exit_code == 2
