"""SynthRooms light and camera: colour temperature, specular lobes, occlusion terms, white balance, JPEG."""
from __future__ import annotations

import doctest

import numpy as np
import pytest

from perspectivenet_core.data.synth import SynthConfig, build_scene
from perspectivenet_core.data.synth import lights as L
from perspectivenet_core.data.synth import palettes as P
from perspectivenet_core.data.synth.occlusion import EDGE_DARK, room_edges, wall_shadows
from perspectivenet_core.data.synth.shade import _lighting, to_uint8

SMALL = SynthConfig(size=(160, 120))


def test_kelvin_rgb_is_warm_to_cool_with_unit_luminance():
    assert doctest.testmod(L).failed == 0
    warm, day, sky = L.kelvin_rgb(2700.0), L.kelvin_rgb(6600.0), L.kelvin_rgb(9000.0)
    for c in (warm, day, sky):
        assert float(L.LUMA @ c) == pytest.approx(1.0, abs=1e-5)
    assert warm[0] > warm[1] > warm[2]  # a bulb: orange
    assert sky[2] > sky[0]  # shade: blue
    np.testing.assert_allclose(day, 1.0, atol=0.01)


def _one_light(material: int, towards: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
    """Lighting of one pixel facing the camera (normal −z) lit by a white directional light."""
    lights = L.Lights(ambient=0.0, ambient_colour=np.ones(3, np.float32), sun_dir=towards.astype(np.float32), sun=1.0,
                      sun_colour=np.ones(3, np.float32), lamp_pos=np.zeros((0, 3), np.float32),
                      lamp_power=np.zeros(0, np.float32), lamp_colour=np.zeros((0, 3), np.float32))
    normal = np.array([[0.0], [0.0], [-1.0]], np.float32)
    p = np.array([[0.0], [0.0], [2.0]], np.float32)
    return _lighting(lights, normal, p, p / 2.0, np.array([material], np.int32))


def test_glossy_materials_have_a_highlight_and_fabric_none():
    mirror = np.array([0.0, 0.0, -1.0])  # light from behind the camera: the half vector is the normal
    aside = np.array([0.8, 0.0, -0.6])
    for mat in (P.PLASTIC, P.LEATHER, P.CERAMIC, P.METAL):
        diffuse, spec = _one_light(mat, mirror)
        ks, gloss = P.REFLECTANCE[mat]
        assert diffuse[:, 0] == pytest.approx(1.0, abs=1e-5)
        np.testing.assert_allclose(spec[:, 0], ks * (gloss + 8) / 8, rtol=1e-4)
        assert (_one_light(mat, aside)[1][:, 0] < spec[:, 0] * 0.5).all()  # a lobe, not a constant
    diffuse, spec = _one_light(P.FABRIC, mirror)
    assert spec is None and diffuse[:, 0] == pytest.approx(1.0, abs=1e-5)


def test_room_edges_and_wall_shadows_darken_where_surfaces_meet():
    scene = build_scene(3000004, SMALL)
    ray, cam, room = scene.raycast, scene.camera, scene.room
    d = cam.ray_directions()
    p = (d * ray.depth[None]).reshape(3, -1)
    edges = room_edges(ray, p, room)
    assert edges.min() >= (1 - EDGE_DARK) ** 2 - 1e-6 and edges.max() <= 1.0
    # Room pixels: the darkest are within a few tens of centimetres of another room plane.
    rx = np.cos(room.yaw) * p[0] - np.sin(room.yaw) * p[2]
    on_room = ray.part.ravel() < 0
    near_wall = on_room & (ray.face.ravel() == 4) & (np.minimum(rx - room.x0, room.x1 - rx) < 0.1)
    middle = on_room & (ray.face.ravel() == 4) & (np.minimum(rx - room.x0, room.x1 - rx) > 1.0)
    if near_wall.any() and middle.any():
        assert edges[near_wall].mean() < edges[middle].mean() - 0.1
    walls = wall_shadows(ray, p, scene.objects, room)
    assert walls.max() <= 1.0 and (walls[ray.part.ravel() >= 0] == 1.0).all()


def test_white_balance_neutralises_the_lights_when_fully_corrected():
    rng = np.random.Generator(np.random.PCG64(1))
    warm = L.kelvin_rgb(2800.0)
    lights = L.Lights(0.3, warm, np.array([0, -1, 0], np.float32), 0.5, warm, np.zeros((1, 3), np.float32),
                      np.array([0.5], np.float32), warm[None])
    gains = L.white_balance(lights, rng, (1.0, 1.0), 0.0)
    out = gains * warm
    np.testing.assert_allclose(out / out.mean(), 1.0, atol=1e-4)
    assert float(L.LUMA @ out) == pytest.approx(1.0, abs=1e-4)  # exposure unchanged


def test_jpeg_is_the_last_step_and_stays_close():
    rng = np.random.Generator(np.random.PCG64(0))
    grey = rng.uniform(0.1, 0.6, (1, 3, 4)).astype(np.float32)
    rgb = np.repeat(np.repeat(grey * np.array([1.0, 0.9, 0.8], np.float32)[:, None, None], 16, 1), 16, 2)  # flat areas
    plain = to_uint8(rgb, np.random.Generator(np.random.PCG64(3)), exposure=1.0, noise_std=0.0, blur_sigma=0.0)
    jpeg = to_uint8(rgb, np.random.Generator(np.random.PCG64(3)), exposure=1.0, noise_std=0.0, blur_sigma=0.0,
                    jpeg_quality=60)
    assert plain.shape == jpeg.shape == (48, 64, 3) and jpeg.dtype == np.uint8
    err = np.abs(plain.astype(int) - jpeg.astype(int))
    assert err.max() > 0 and err.mean() < 4.0


def test_lamps_and_windows_light_the_scene_within_range():
    for seed in range(3000000, 3000006):
        scene = build_scene(seed, SMALL)
        img = scene.record.image
        assert 20 < img.mean() < 235, f"scene {seed} is black or white: mean {img.mean():.1f}"


def test_wood_grain_shows_at_the_scale_a_crop_sees_it():
    """Across a door front (a 60 × 40 cm face, sampled every 5 mm, about a pixel of a cabinet 2 m away)
    light and dark grain differ by 15 % of the colour or more, about a mean near the palette colour; a
    grain a few per cent deep reads as cardboard (ImageNet "carton") in the realism measure.
    """
    from perspectivenet_core.data.synth.textures import wood

    u, v = np.meshgrid(np.arange(-0.3, 0.3, 0.005), np.arange(-0.2, 0.2, 0.005))
    n = u.size
    q = np.stack([u.ravel(), v.ravel(), np.zeros(n)]).astype(np.float32)  # a face normal to z
    size = np.tile(np.array([[0.6], [0.4], [0.02]], np.float32), (1, n))
    base = np.full((3, n), 0.6, np.float32)
    for phase in (0.1, 0.7, 2.3):
        mod = wood(base, q, np.full(n, 2), size, np.full(n, phase, np.float32))[0] / 0.6
        assert 0.88 < float(mod.mean()) < 1.0
        lo, hi = np.percentile(mod, [5, 95])
        assert hi - lo > 0.15, f"phase {phase}: grain spans only {hi - lo:.3f} of the colour"
        step = np.abs(np.diff(mod.reshape(u.shape), axis=0))  # next sample across the grain
        assert float(np.median(step)) > 0.01, "no fine grain between neighbouring samples"
