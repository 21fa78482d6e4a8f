"""The rig's deferred right image, and the texture work done once: the same bytes as before."""

from __future__ import annotations

import dataclasses
import pickle

import numpy as np
import pytest

from ballbot.hal.messages import StereoFrame

pytestmark = [pytest.mark.sim]


def eager_pairs(world, rng, captures, steps):
    """What the rig made before it deferred: render both, then blur and noise left, right."""
    import mujoco

    from sim.rendering import StereoRenderer
    from sim.sensors import ImageModel

    renderer, model, pairs = StereoRenderer(world.model), ImageModel(), []
    for _ in range(captures):
        mujoco.mj_step(world.model, world.data, nstep=steps)
        left, right = renderer.render_pair(world.data)
        pairs.append((model.apply(left, rng), model.apply(right, rng)))
    renderer.close()
    return pairs


@pytest.mark.render
def test_deferred_right_images_are_the_eager_ones_whenever_they_are_read(make_sim):
    import mujoco

    from sim.camera_rig import SimCameraRig

    world, _ = make_sim({"sim": {"cameras": False}})
    world.set_drive_duty(0.3)
    world.set_steering(0.3)
    state = mujoco.MjData(world.model)
    mujoco.mj_copyData(state, world.model, world.data)
    eager_rng = np.random.default_rng(5)
    expected = eager_pairs(world, eager_rng, captures=9, steps=40)
    mujoco.mj_copyData(world.data, world.model, state)
    rig_rng = np.random.default_rng(5)
    rig = SimCameraRig(world, 15.0, rng=rig_rng)
    kept, read_now = [], 0
    for k in range(9):
        mujoco.mj_step(world.model, world.data, nstep=40)
        rig.capture()
        (frame,) = rig.poll()
        assert isinstance(frame, StereoFrame)
        np.testing.assert_array_equal(frame.left, expected[k][0])
        if k % 3 == 0:  # read at once
            np.testing.assert_array_equal(frame.right, expected[k][1])
            read_now += 1
        elif k % 3 == 1:  # read after the physics moved on and later pairs were exposed
            kept.append((frame, expected[k][1]))
        del frame  # k % 3 == 2: never read
    rig.close()
    for frame, right in kept:
        np.testing.assert_array_equal(frame.right, right)
    assert rig.right_images_made == read_now + len(kept)
    # The noise was drawn in the eager order: the generators stand at the same place.
    assert rig_rng.bit_generator.state == eager_rng.bit_generator.state


def test_deferred_frame_makes_its_right_image_once_and_stays_frozen():
    from sim.deferred_frame import DeferredStereoFrame

    left = np.zeros((4, 6, 3), np.uint8)
    calls = []

    def make() -> np.ndarray:
        calls.append(1)
        return np.full((4, 6, 3), 7, np.uint8)

    frame = DeferredStereoFrame(t_s=0.5, left=left, pan_rad=0.0, tilt_rad=0.1, make_right=make)
    assert not frame.right_made and not calls
    assert frame.right[0, 0, 0] == 7 and frame.right[3, 5, 2] == 7
    assert len(calls) == 1 and frame.right_made
    with pytest.raises(dataclasses.FrozenInstanceError):
        frame.right = left
    moved = dataclasses.replace(frame, t_s=1.0)
    assert moved.t_s == 1.0 and moved.right[0, 0, 0] == 7
    again = pickle.loads(pickle.dumps(frame))
    np.testing.assert_array_equal(again.right, frame.right)
    with pytest.raises(ValueError, match="exactly one"):
        DeferredStereoFrame(t_s=0.0, left=left, pan_rad=0.0, tilt_rad=0.0)


def test_deferred_frame_rejects_a_right_image_unlike_the_left():
    from sim.deferred_frame import DeferredStereoFrame

    frame = DeferredStereoFrame(
        t_s=0.0,
        left=np.zeros((4, 6, 3), np.uint8),
        pan_rad=0.0,
        tilt_rad=0.0,
        make_right=lambda: np.zeros((4, 5, 3), np.uint8),
    )
    with pytest.raises(ValueError, match="deferred right image"):
        frame.right  # noqa: B018


def test_image_model_in_place_is_the_float32_formula():
    import cv2

    from sim.sensors import ImageModel

    image = np.random.default_rng(1).integers(0, 256, (24, 32, 3), dtype=np.uint8)
    model = ImageModel()
    rng = np.random.default_rng(2)
    noise = rng.standard_normal(image.shape, dtype=np.float32) * model.noise_std
    blurred = cv2.GaussianBlur(image, (0, 0), model.blur_sigma_px)
    formula = np.clip(blurred.astype(np.float32) + noise, 0, 255).astype(np.uint8)
    np.testing.assert_array_equal(model.apply(image, np.random.default_rng(2)), formula)
    muted = dataclasses.replace(model, saturation=0.5, chroma_blur_sigma_px=1.6)
    applied = muted.apply(image, np.random.default_rng(2))
    np.testing.assert_array_equal(applied, muted.colour(formula))


def test_cached_grain_and_blocked_texture_are_the_whole_array_formulas():
    import cv2

    from sim import surface

    shape = (150, 97)
    cached = surface.grain(shape)
    assert surface.grain(shape) is cached and not cached.flags.writeable
    uncached = surface.grain.__wrapped__(shape)
    np.testing.assert_array_equal(cached, uncached)
    rng = np.random.default_rng(surface.SEED)
    fine = rng.standard_normal(shape, dtype=np.float32) * surface.FINE
    mottle = cv2.GaussianBlur(
        rng.standard_normal(shape, dtype=np.float32), (0, 0), surface.MOTTLE_TEXELS
    )
    mottle *= surface.MOTTLE / max(float(mottle.std()), 1e-6)
    np.testing.assert_array_equal(cached, 1.0 + fine + mottle)
    texture = np.random.default_rng(3).integers(0, 256, (*shape, 3), dtype=np.uint8)
    whole = np.clip(texture.astype(np.float32) * cached[..., None], 0.0, 255.0)
    np.testing.assert_array_equal(surface.grained(texture), whole.astype(np.uint8))


def test_court_texture_does_not_depend_on_its_block_size(monkeypatch):
    from ballbot import court_raster
    from ballbot.court_raster import SurfaceColours, court_texture
    from ballbot.geometry import itf_doubles_court

    court = itf_doubles_court()
    colours = SurfaceColours(
        court_rgb=(0.2, 0.4, 0.6), runoff_rgb=(0.3, 0.5, 0.3), line_rgb=(0.95, 0.95, 0.95)
    )
    args = {"half_extent_m": court.area_half_extent_m, "texel_m": 0.05}
    blocked = court_texture(court, colours, **args)
    monkeypatch.setattr(court_raster, "ROWS_PER_BLOCK", 10_000)  # one block: the whole raster
    np.testing.assert_array_equal(court_texture(court, colours, **args), blocked)
    monkeypatch.setattr(court_raster, "ROWS_PER_BLOCK", 7)
    np.testing.assert_array_equal(court_texture(court, colours, **args), blocked)
