"""CameraErrorModel's in-place arithmetic gives the frames of its formula, written out plainly, to the bit."""

import numpy as np
import pytest

from armbt.drivers.sim.camera import BankedNoiseErrors, CameraErrorModel
from armbt.drivers.sim.realism import CameraErrors, RealismDraw, RealismProfile


def _draw(noise_mm, holes, gains, seed):
    profile = RealismProfile(name="test", camera=CameraErrors(depth_noise_mm=noise_mm, depth_holes=holes))
    return RealismDraw(profile, np.zeros(5), np.ones(2), np.zeros(2), np.array(gains), seed, 0)


def _plain_near_edges(depth):
    """Both pixels of every step > 10 mm between row or column neighbours, then a 3 x 3 dilation."""
    jump = np.zeros(depth.shape, bool)
    dx = np.abs(np.diff(depth, axis=1)) > 0.010
    dy = np.abs(np.diff(depth, axis=0)) > 0.010
    jump[:, :-1] |= dx
    jump[:, 1:] |= dx
    jump[:-1, :] |= dy
    jump[1:, :] |= dy
    padded = np.pad(jump, 1)
    h, w = depth.shape
    return np.any([padded[r:r + h, c:c + w] for r in range(3) for c in range(3)], axis=0)


def _plain_apply(draw, frame, rgb, depth):
    """The class text's formula as plain float32 expressions: noise, holes, no return, gains."""
    errors = draw.camera
    rng = np.random.default_rng([int(draw.noise_seed), frame])
    valid = depth > 0
    out = depth.astype(np.float32, copy=True)
    if errors.depth_noise_mm > 0:
        sigma = errors.depth_noise_mm / 1000.0 * (depth / 0.6) ** 2
        out = np.maximum(depth + rng.standard_normal(depth.shape, dtype=np.float32) * sigma, 1e-4)
    if errors.depth_holes > 0:
        rows, cols = np.nonzero(_plain_near_edges(depth))
        hole = rng.random(len(rows)) < errors.depth_holes
        out[rows[hole], cols[hole]] = 0.0
    out[~valid] = 0.0
    gains = np.asarray(draw.colour_gains, dtype=np.float32)
    if np.any(gains != 1.0):
        rgb = np.clip(np.rint(rgb.astype(np.float32) * gains), 0, 255).astype(np.uint8)
    return rgb, out


def _scene(rng, h, w):
    """A depth field like a render's: a tilted board, boxes with steps on both sides of the 10 mm edge
    threshold (to the float32 ulp), holes of no return and a NaN; and a colour frame of every level."""
    y, x = np.mgrid[0:h, 0:w]
    depth = (0.95 + 0.0001 * x + 0.00005 * y).astype(np.float32)
    for _ in range(12):
        r, c = rng.integers(0, h - 8), rng.integers(0, w - 8)
        step = rng.choice([np.nextafter(np.float32(0.010), np.float32(0)), np.float32(0.010),
                           np.nextafter(np.float32(0.010), np.float32(1)), 0.004, 0.05, 0.3])
        depth[r:r + rng.integers(3, 40), c:c + rng.integers(3, 40)] -= np.float32(step)
    depth[rng.random((h, w)) < 0.01] = 0.0
    depth[rng.integers(h), rng.integers(w)] = np.nan
    rgb = rng.integers(0, 256, (h, w, 3), dtype=np.uint8)
    return rgb, depth


@pytest.mark.parametrize("noise_mm, holes, gains", [
    (3.0, 0.1, (1.04, 1.0, 0.93)),  # like the typical profile
    (6.0, 0.0, (1.0, 1.0, 1.0)),  # noise alone
    (0.0, 0.25, (1.0, 1.0, 1.0)),  # holes alone
    (0.0, 0.0, (1.2, 0.5, 1.49)),  # colour alone
    (2, 1.0, (0.8, 1.3, 1.0)),  # a whole-number noise, every edge pixel a hole
])
def test_frames_equal_the_formula_bit_for_bit(noise_mm, holes, gains):
    rng = np.random.default_rng(7)
    draw = _draw(noise_mm, holes, gains, seed=int(rng.integers(2**31)))
    model = CameraErrorModel(draw)
    for frame, (h, w) in enumerate([(120, 160), (97, 131), (480, 640)]):
        rgb, depth = _scene(rng, h, w)
        want_rgb, want_depth = _plain_apply(draw, frame, rgb, depth)
        kept_rgb, kept_depth = rgb.copy(), depth.copy()
        got_rgb, got_depth = model.apply(rgb, depth)
        assert got_depth.dtype == np.float32 and got_depth.shape == depth.shape
        assert np.array_equal(got_depth.view(np.uint32), want_depth.view(np.uint32))  # (bits: -0.0, NaN too)
        assert np.array_equal(got_rgb, want_rgb)
        assert np.array_equal(rgb, kept_rgb) and np.array_equal(depth.view(np.uint32), kept_depth.view(np.uint32))
    assert model.frames == 3


def test_edges_equal_the_plain_definition_at_the_threshold():
    rng = np.random.default_rng(11)
    for h, w in [(2, 2), (5, 3), (64, 80)]:
        _, depth = _scene(rng, max(h, 9), max(w, 9))
        depth = depth[:h, :w]
        near = CameraErrorModel.near_edges(depth)
        assert near.dtype == bool and np.array_equal(near, _plain_near_edges(depth))
    step = np.full((6, 6), 1.0, np.float32)
    step[:, 3:] += np.float32(0.0101)  # just over 10 mm between columns 2 and 3: columns 1..4 are near it
    assert CameraErrorModel.near_edges(step).all(axis=0).tolist() == [False, True, True, True, True, False]
    step[:, 3:] = np.float32(1.0) + np.float32(0.0099)  # just under: no edge
    assert not CameraErrorModel.near_edges(step).any()


def test_a_painted_frame_takes_the_gains_in_its_painting_as_a_frame_looked_up_after(sim):
    """The recordings' frame paints the gains into its faces and background: the frame equals the ungained
    painted frame with every pixel through the gain table; its depth errors are the model's as ever."""
    from armbt.drivers.sim.camera import CameraConfig, SimCamera
    from armbt.drivers.sim.scenes import scene_from_dict

    scene = {"blocks": [{"colour": "red", "size": "large", "x": 0.20, "y": 0.30, "yaw": "20 deg"},
                        {"colour": "blue", "size": "small", "x": -0.25, "y": 0.05}]}
    backend = sim(scene_from_dict(scene))
    backend.world.set_joint_positions([0.5, -0.4, 0.3, 0.9, 0.4])
    draw = _draw(3.0, 0.1, (1.3, 0.7, 1.05), seed=9)
    camera = SimCamera(backend.world, CameraConfig(width=320, height=240, realism=draw))
    raster, reference = camera.rasteriser(), CameraErrorModel(draw)
    poses = raster.snapshot()
    for _ in range(2):  # (the second frame from the cached gained background)
        rgb, depth = camera.render(poses, painted=True)
        plain_rgb, plain_depth = raster.render_painted(poses)
        assert np.array_equal(rgb, CameraErrorModel.apply_gains(plain_rgb, draw.colour_gains))
        assert np.array_equal(depth.view(np.uint32), reference.apply_depth(plain_depth).view(np.uint32))
    blue = (plain_rgb[..., 2] > 150) & (plain_rgb[..., 0] < 60)
    assert blue.sum() > 20 and not np.array_equal(rgb[blue], plain_rgb[blue])  # a block, gained


def test_banked_noise_has_the_noise_distribution_and_is_the_same_for_the_same_seed():
    """The dataset camera's noise read from its bank: per pixel N(0, sigma^2) over a frame, a frame's noise
    unlike the last one's, the same frames again from the same seed, another seed other frames."""
    rng = np.random.default_rng(5)
    _, depth = _scene(rng, 240, 320)
    depth[~(depth > 0)] = 0.9  # (every pixel a return: the noise is seen everywhere)
    sigma = 6.0 / 1000.0 * (depth / 0.6) ** 2
    draw = _draw(6.0, 0.0, (1.0, 1.0, 1.0), seed=21)
    runs = [BankedNoiseErrors(draw), BankedNoiseErrors(draw), BankedNoiseErrors(_draw(6.0, 0.0, (1, 1, 1), seed=22))]
    frames = [[model.apply_depth(depth) for _ in range(4)] for model in runs]
    for a, b in zip(frames[0], frames[1]):
        assert np.array_equal(a.view(np.uint32), b.view(np.uint32))
    for a, c in zip(frames[0], frames[2]):
        assert not np.array_equal(a, c)
    normalised = [(frame - depth) / sigma for frame in frames[0]]
    for z in normalised:
        assert abs(float(z.mean())) < 0.02 and abs(float(z.std()) - 1.0) < 0.02
        assert abs(float(np.mean(z ** 4)) - 3.0) < 0.1  # (Gaussian tails, not a uniform's 1.8)
    assert not np.allclose(normalised[0], normalised[1])
    assert abs(float(np.corrcoef(normalised[0].ravel(), normalised[1].ravel())[0, 1])) < 0.02


@pytest.mark.parametrize("holes", [0.1, 0.3, 1.0])
def test_banked_holes_fall_near_edges_at_the_drawn_rate_and_gains_are_the_models(holes):
    """The banked model's holes: only pixels near an edge, about ``depth_holes`` of them, other ones each
    frame, the same frames from the same seed; no return stays no return; colour gains as the model's."""
    rng = np.random.default_rng(3)
    draw = _draw(0.0, holes, (1.1, 0.9, 1.0), seed=4)
    runs, model = [BankedNoiseErrors(draw), BankedNoiseErrors(draw)], CameraErrorModel(draw)
    rgb, depth = _scene(rng, 240, 320)
    near, valid = _plain_near_edges(depth), depth > 0
    frames = [[banked.apply(rgb, depth) for _ in range(3)] for banked in runs]
    for (got_rgb, got), (again_rgb, again) in zip(*frames):
        assert np.array_equal(got.view(np.uint32), again.view(np.uint32)) and np.array_equal(got_rgb, again_rgb)
        assert np.array_equal(got_rgb, model.apply_colour(rgb))
        hole = valid & (got == 0)
        assert not (hole & ~near).any()  # (off the edges every return is kept, its depth unchanged)
        assert np.array_equal(got[valid & ~hole], depth[valid & ~hole]) and not got[~valid].any()
        rate = hole.sum() / (near & valid).sum()
        assert abs(rate - holes) < 0.03, rate
    first, second = (f[1] == 0 for f in frames[0][:2])
    assert holes == 1.0 or not np.array_equal(first, second)


@pytest.mark.parametrize("noise_mm, holes", [(3.0, 0.1), (0.0, 0.3), (6.0, 0.0), (0.0, 0.0)])
def test_banked_levels_are_the_grey_levels_of_the_banked_frame(noise_mm, holes):
    """The dataset camera's depth worked out in grey levels is its frame in metres turned into levels:
    the same holes and no return (0), every other pixel within a level's rounding, the same frames."""
    from armbt.drivers.sim.camera import grey_levels

    rng = np.random.default_rng(8)
    draw = _draw(noise_mm, holes, (1.0, 1.0, 1.0), seed=12)
    in_metres, in_levels = BankedNoiseErrors(draw), BankedNoiseErrors(draw)
    for _ in range(3):
        _, depth = _scene(rng, 240, 320)
        depth[:20] = 0.42  # nearer than the range: its first level
        depth[-20:] = 1.9  # beyond it: the last
        want = grey_levels(in_metres.apply_depth(depth), (0.5, 1.3))
        got = in_levels.depth_levels(depth, (0.5, 1.3))
        assert got.dtype == np.uint8 and got.shape == depth.shape
        assert np.array_equal(got == 0, want == 0)
        assert np.abs(got.astype(int) - want).max() <= 1 and (got != want).mean() < 0.01
        near, far = got[:20], got[-20:]
        assert (near[near > 0] == 1).all() and (far[far > 0] == 255).all() and (near > 0).any() and (far > 0).any()
