"""Shading: normals, procedural albedo, diffuse + specular light (lights.py), occlusion, the camera's output.

Convention: normals are unit vectors in L pointing out of the surface towards the
camera side (a box face's, or a curved part's quadric gradient); light directions
point from the surface to the light. Colours are linear in [0, 1] until
:func:`to_uint8` applies white balance, exposure and the display gamma.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .parts import CONE, CYLINDER, CYLINDER_X, CYLINDER_Z
from .lights import Lights, WindowPatch
from .occlusion import occlusion_factor
from .placement import Placed, Room
from .render import PartTable, Raycast, RoomLook, cone_radii
from . import palettes as P
from .textures import EMISSIVE, TEXTURES, plain

#: Lookup tables over material ids: has a texture (not plain), emits light.
_TEXTURED = np.array([TEXTURES[m] is not plain for m in range(P.NUM_MATERIALS)])
_EMISSIVE = np.array([m in EMISSIVE for m in range(P.NUM_MATERIALS)])

#: Room face (RoomLook order: walls left, right, back, front, floor, ceiling) of each face code
#: ``2·axis + (coordinate > 0)`` in room coordinates (y down: +y is the floor).
ROOM_FACE_OF_CODE = (0, 1, 5, 4, 2, 3)
#: Diffuse share of a metal's albedo (the rest of its light is the tinted specular lobe).
METAL_DIFFUSE = 0.35
#: Soft edge of the sun patch: its penumbra grows by this share of the distance to the window.
PATCH_SOFTNESS = 0.02

_SPEC = np.array([P.REFLECTANCE.get(m, (0.0, 1.0))[0] for m in range(P.NUM_MATERIALS)], dtype=np.float32)
_GLOSS = np.array([P.REFLECTANCE.get(m, (0.0, 1.0))[1] for m in range(P.NUM_MATERIALS)], dtype=np.float32)
_METALLIC = np.array([m in P.METALLIC for m in range(P.NUM_MATERIALS)])


@dataclass
class SurfaceTable:
    """Every surface of the scene: the parts, then the room as one more (inside-out) box.

    Per surface ``k``: centre (3, S), yaw cos/sin, reciprocal half sizes, phase; per
    face code ``6k + 2·axis + (local coordinate > 0)``: normal in L, material, colour.
    """

    centre: np.ndarray  # (3, S) float32, L
    cos: np.ndarray  # (S,) float32
    sin: np.ndarray
    inv_half: np.ndarray  # (3, S) float32
    size: np.ndarray  # (3, S) float32 full sizes
    phase: np.ndarray  # (S,) float32
    normal: np.ndarray  # (3, 6S) float32
    material: np.ndarray  # (6S,) int32
    colour: np.ndarray  # (3, 6S) float32
    shape: np.ndarray  # (S,) int8 part shape (the room: BOX)
    cone: np.ndarray  # (2, S) float32 a CONE's section radius α + β·y (render.cone_radii), else (1, 0)

    @staticmethod
    def build(table: PartTable, room: Room, look: RoomLook) -> "SurfaceTable":
        rc = room.from_room((room.x0 + room.x1) / 2, (room.z0 + room.z1) / 2)
        centre = np.vstack([table.centre, [[rc[0], (room.floor + room.ceiling) / 2, rc[1]]]])
        half = np.vstack([table.half, [[(room.x1 - room.x0) / 2, (room.floor - room.ceiling) / 2,
                                        (room.z1 - room.z0) / 2]]])
        yaw = np.append(table.yaw, room.yaw)
        n = len(yaw)
        codes = np.arange(6)
        local = np.zeros((6, 3))
        local[codes, codes // 2] = np.where(codes % 2 == 1, 1.0, -1.0)  # outward normal of each face code
        c, s = np.cos(yaw)[:, None], np.sin(yaw)[:, None]
        nx = c * local[None, :, 0] + s * local[None, :, 2]
        nz = -s * local[None, :, 0] + c * local[None, :, 2]
        normal = np.stack([nx, np.broadcast_to(local[None, :, 1], nx.shape), nz])  # (3, S, 6)
        normal[:, -1] *= -1  # the room is seen from inside
        material = np.repeat(np.append(table.material, 0), 6)
        colour = np.repeat(np.vstack([table.colour, np.zeros((1, 3), np.float32)]), 6, axis=0)
        faces = list(ROOM_FACE_OF_CODE)
        material[-6:] = np.asarray(look.materials)[faces]
        colour[-6:] = look.colours[faces]
        f32 = np.float32
        return SurfaceTable(
            centre=centre.T.astype(f32), cos=np.cos(yaw).astype(f32), sin=np.sin(yaw).astype(f32),
            inv_half=(1.0 / np.maximum(half, 1e-4)).T.astype(f32), size=(2 * half).T.astype(f32),
            phase=np.append(table.phase, look.phase).astype(f32), normal=normal.reshape(3, n * 6).astype(f32),
            material=material.astype(np.int32), colour=colour.T.astype(f32).copy(),
            shape=np.append(table.shape, 0).astype(np.int8),
            cone=np.array([cone_radii(float(p)) if sh == CONE else (1.0, 0.0)
                           for sh, p in zip(np.append(table.shape, 0), np.append(table.param, 0))],
                          dtype=f32).reshape(n, 2).T.copy(),
        )


def _rows(table: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """``table[:, idx]`` for a (C, M) table, gathered row by row (much faster than 2D fancy indexing)."""
    return np.stack([np.take(row, idx) for row in table])


def _curved_normals(normal: np.ndarray, axis: np.ndarray, q: np.ndarray, k: np.ndarray, curved: np.ndarray,
                    st: SurfaceTable) -> None:
    """Replace, in place, the box-face normal and texture axis of pixels on a curved surface.

    The normal is the gradient of the part's quadric at the local hit point ``q`` (in
    half-size units ``q' = q / h`` the gradient is ``g'``, and ``∇ = g' / h``): cylinders
    ``(x', 0, z')`` (and the horizontal ones without their axis' term), the ellipsoid
    ``(x', y', z')``, the cone ``(x', −β(α + β y'), z')``; rotated to L by the part's yaw.
    The texture axis is the dominant axis of the local normal.
    """
    ci = np.flatnonzero(curved)
    if not len(ci):
        return
    kc = k[ci]
    ih = _rows(st.inv_half, kc)
    qs = q[:, ci] * ih
    sh = np.take(st.shape, kc)
    al, be = np.take(st.cone[0], kc), np.take(st.cone[1], kc)
    zero = np.float32(0.0)
    gx = np.where(sh == CYLINDER_X, zero, qs[0])
    gy = np.where(sh == CONE, -be * (al + be * qs[1]), np.where(sh == CYLINDER, zero, qs[1]))
    gz = np.where(sh == CYLINDER_Z, zero, qs[2])
    g = np.stack([gx, gy, gz]) * ih
    g /= np.sqrt(np.einsum("ij,ij->j", g, g))[None] + np.float32(1e-12)
    cy, sy = np.take(st.cos, kc), np.take(st.sin, kc)
    normal[0, ci] = cy * g[0] + sy * g[2]
    normal[1, ci] = g[1]
    normal[2, ci] = -sy * g[0] + cy * g[2]
    axis[ci] = np.argmax(np.abs(g), axis=0)


def _texture(albedo: np.ndarray, materials: np.ndarray, q: np.ndarray, axis: np.ndarray, k: np.ndarray,
             st: SurfaceTable) -> None:
    """Apply the procedural textures in place to ``albedo`` (3, N), the base colours.

    Only pixels of textured materials are touched: they are sorted by material once
    (radix sort of int8 ids), textured slice by slice and scattered back.
    """
    idx = np.flatnonzero(_TEXTURED[materials])
    if not len(idx):
        return
    order = idx[np.argsort(materials[idx].astype(np.int8), kind="stable")]
    sorted_m = materials[order]
    ks = k[order]
    base, qs, size = _rows(albedo, order), _rows(q, order), _rows(st.size, ks)
    axs, phase = axis[order], np.take(st.phase, ks)
    bounds = np.flatnonzero(np.r_[True, sorted_m[1:] != sorted_m[:-1], True])
    for a, b in zip(bounds[:-1], bounds[1:]):
        fn = TEXTURES[int(sorted_m[a])]
        base[:, a:b] = fn(base[:, a:b], qs[:, a:b], axs[a:b], size[:, a:b], phase[a:b])
    for row, vals in zip(albedo, base):
        row[order] = vals


def shade(ray: Raycast, d: np.ndarray, table: PartTable, objects: list[Placed], room: Room, look: RoomLook,
          lights: Lights) -> np.ndarray:
    """Linear RGB image (3, H, W) float32."""
    H, W = ray.depth.shape
    st = SurfaceTable.build(table, room, look)
    p = (d * ray.depth[None]).reshape(3, H * W)  # hit points in L
    k = ray.part.ravel().astype(np.intp)
    k[k < 0] = len(st.cos) - 1
    cy, sy = np.take(st.cos, k), np.take(st.sin, k)
    c = _rows(st.centre, k)
    rx, ry, rz = p[0] - c[0], p[1] - c[1], p[2] - c[2]
    q = np.stack([cy * rx - sy * rz, ry, sy * rx + cy * rz])  # local coordinates
    ratio = np.abs(q) * _rows(st.inv_half, k)
    on_y = ratio[1] > ratio[0]
    on_z = ratio[2] > np.maximum(ratio[0], ratio[1])
    on_x = ~(on_y | on_z)
    on_y &= ~on_z
    axis = on_y.astype(np.intp) + 2 * on_z
    positive = (on_x & (q[0] > 0)) | (on_y & (q[1] > 0)) | (on_z & (q[2] > 0))
    code = 6 * k + 2 * axis + positive
    normal = _rows(st.normal, code)
    _curved_normals(normal, axis, q, k, ray.curved.ravel(), st)
    materials = np.take(st.material, code)
    albedo = _rows(st.colour, code)
    _texture(albedo, materials, q, axis, k, st)
    metal = np.flatnonzero(_METALLIC[materials])
    spec_col = np.ones_like(albedo) if len(metal) else None
    if len(metal):
        for row, alb in zip(spec_col, albedo):
            row[metal] = alb[metal]
            alb[metal] *= np.float32(METAL_DIFFUSE)
    diffuse, spec = _lighting(lights, normal, p, d.reshape(3, H * W), materials)
    if lights.patch is not None:
        diffuse += _sun_patch(lights, lights.patch, normal, p, k == len(st.cos) - 1)
    occlusion = occlusion_factor(ray, p, objects, room)
    rgb = albedo * diffuse
    if spec is not None:
        rgb += spec if spec_col is None else spec * spec_col
    rgb *= occlusion[None]
    glow = np.flatnonzero(_EMISSIVE[materials])
    for row, alb in zip(rgb, albedo):
        row[glow] = alb[glow] * np.float32(0.85) + row[glow] * np.float32(0.15)
    return rgb.reshape(3, H, W)


def _lighting(lights: Lights, normal: np.ndarray, p: np.ndarray, rays: np.ndarray, materials: np.ndarray
              ) -> tuple[np.ndarray, np.ndarray | None]:
    """Diffuse irradiance (3, N) and specular radiance (3, N) or None, in linear RGB.

    Hemispheric ambient (a little darker facing down), the directional light, and each point
    lamp (Lambert, intensity ``2·power·cos θ / (1 + d²/9)``); the specular lobe is a normalised
    Blinn-Phong ``strength · (g + 8) / 8 · (n·h)^g · (n·l)`` on the pixels of glossy materials,
    with ``(n·h)^g ≈ exp(g·(n·h − 1))`` (equal to first order at the peak, both ≈ 0 away from it).
    Per lamp the distance and cosine come from dot products computed once (``p·p``, ``n·p``).
    Highlights come from the directional light and the ceiling lamp (the first); the other
    lamps, inside their shades, light diffusely only. ``rays`` (3, N) are the pixels' ray directions.
    """
    f32 = np.float32
    sky = lights.ambient * (f32(0.95) - f32(0.05) * normal[1])
    irr = [sky]
    cols = [lights.ambient_colour]
    gi = np.flatnonzero(_SPEC[materials] > 0)
    mg = np.take(materials, gi)
    ks, gl = np.take(_SPEC, mg), np.take(_GLOSS, mg)
    norm = ks * (gl + f32(8.0)) / f32(8.0)
    spec = np.zeros((3, len(gi)), np.float32)
    ng, vg = normal[:, gi], -rays[:, gi]
    vg /= np.sqrt(np.einsum("ij,ij->j", vg, vg))[None]

    def lobe(l_dir: np.ndarray, strength: np.ndarray) -> np.ndarray:
        h = l_dir + vg
        nh = np.einsum("ij,ij->j", ng, h) / np.sqrt(np.einsum("ij,ij->j", h, h) + f32(1e-12))
        return norm * np.exp(gl * (nh - f32(1.0))) * strength

    cos_sun = np.maximum(lights.sun_dir @ normal, f32(0.0))
    irr.append(f32(lights.sun) * cos_sun)
    cols.append(lights.sun_colour)
    if len(gi):
        spec += lobe(lights.sun_dir[:, None], f32(lights.sun) * np.take(cos_sun, gi))[None] * lights.sun_colour[:, None]
    pp = np.einsum("ij,ij->j", p, p)
    n_p = np.einsum("ij,ij->j", normal, p)
    for i, (pos, power, colour) in enumerate(zip(lights.lamp_pos, lights.lamp_power, lights.lamp_colour)):
        pos_p = pos[0] * p[0] + pos[1] * p[1] + pos[2] * p[2]
        dist2 = pp - f32(2.0) * pos_p + f32(pos @ pos + 0.01)
        inv = f32(1.0) / np.sqrt(dist2)
        n_pos = pos[0] * normal[0] + pos[1] * normal[1] + pos[2] * normal[2]
        cos_lamp = np.maximum((n_pos - n_p) * inv, f32(0.0))
        lamp = f32(2.0 * power) * cos_lamp / (f32(1.0) + dist2 / f32(9.0))
        irr.append(lamp)
        cols.append(colour)
        if len(gi) and i == 0:
            to_lamp = (pos[:, None] - p[:, gi]) * np.take(inv, gi)[None]
            spec += lobe(to_lamp, np.take(lamp, gi))[None] * colour[:, None]
    # Σ irradiance ⊗ colour, channel by channel.
    cols = np.asarray(cols, np.float32)
    diffuse = np.empty((3, p.shape[1]), np.float32)
    for ch in range(3):
        acc = irr[0] * cols[0, ch]
        for term, col in zip(irr[1:], cols[1:, ch]):
            acc += term * col
        diffuse[ch] = acc
    if not len(gi):
        return diffuse, None
    full = np.zeros_like(diffuse)
    for row, vals in zip(full, spec):
        row[gi] = vals
    return diffuse, full


def _sun_patch(lights: Lights, patch: WindowPatch, normal: np.ndarray, p: np.ndarray, on_room: np.ndarray
               ) -> np.ndarray:
    """(3, N) irradiance of the sun through the window on the room's surfaces (floor, walls, ceiling).

    Each room point looks towards the sun: where that ray crosses the window's plane inside
    the window (less a soft edge growing with the distance), the point is in the patch.
    """
    f32 = np.float32
    out = np.zeros((3, p.shape[1]), np.float32)
    idx = np.flatnonzero(on_room)
    denom = float(lights.sun_dir @ patch.normal)
    if not len(idx) or denom <= 1e-3:
        return out
    rel = patch.centre[:, None] - p[:, idx]
    t = (patch.normal @ rel) / f32(denom)
    hit = rel - t[None] * lights.sun_dir[:, None]  # window centre − crossing point
    soft = f32(PATCH_SOFTNESS) * np.maximum(t, f32(0.0)) + f32(0.01)
    inside = np.ones(len(idx), np.float32)
    for axis, half in ((patch.right, patch.half[0]), (patch.up, patch.half[1])):
        inside *= np.clip((f32(half) - np.abs(axis @ hit)) / soft, 0.0, 1.0)
    cos = np.maximum(lights.sun_dir @ normal[:, idx], f32(0.0))
    val = f32(patch.power) * inside * cos * (t > 0.05)
    for row, c in zip(out, lights.sun_colour):
        row[idx] = val * c
    return out


def auto_exposure(rgb: np.ndarray, key: float, gain: tuple[float, float]) -> float:
    """Exposure that brings the mean linear luminance of ``rgb`` (3, H, W) to ``key``, clipped to ``gain``."""
    from .lights import LUMA

    mean = float(LUMA @ rgb[:, ::4, ::4].reshape(3, -1).mean(1))
    return float(np.clip(key / max(mean, 1e-6), *gain))


def to_uint8(rgb: np.ndarray, rng: np.random.Generator, *, exposure: float, noise_std: float,
             blur_sigma: float, white_balance: np.ndarray | None = None, jpeg_quality: int | None = None
             ) -> np.ndarray:
    """Exposure and white balance, optional blur, display gamma, sensor noise, quantisation, optional JPEG.

    (3, H, W) linear → (H, W, 3) uint8 RGB. ``white_balance`` (3,) multiplies the channels with the
    exposure; ``jpeg_quality`` (0–100) compresses and decodes the image as the last step.
    """
    import cv2

    gain = np.full(3, exposure, np.float32) if white_balance is None else (exposure * white_balance).astype(np.float32)
    img = np.sqrt(np.clip(rgb * gain[:, None, None], 0.0, 1.0))
    img = cv2.merge([img[0], img[1], img[2]]) * np.float32(255.0)
    if blur_sigma > 0:
        img = cv2.GaussianBlur(img, (0, 0), blur_sigma)
    if noise_std > 0:  # luminance noise, one draw per pixel shared by the channels
        img += (rng.standard_normal(img.shape[:2], dtype=np.float32) * np.float32(noise_std))[..., None]
    out = np.clip(img + 0.5, 0, 255).astype(np.uint8)
    if jpeg_quality is not None:
        ok, buf = cv2.imencode(".jpg", out[..., ::-1], [cv2.IMWRITE_JPEG_QUALITY, int(jpeg_quality)])
        if not ok:
            raise RuntimeError(f"JPEG encoding failed at quality {jpeg_quality!r}")
        out = np.ascontiguousarray(cv2.imdecode(buf, cv2.IMREAD_COLOR)[..., ::-1])
    return out
