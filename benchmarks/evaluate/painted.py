"""The painted-scale measures of a method's objects: vocabulary, lattice and reuse, read in
orthographic albedo views at the world size of one pixel of the style as the method paints it.

Per object the views are ``leakage.ortho_views`` along the 14 chart directions, each face only in
the view of its nearest direction (its chart's, so the painter's canvas is seen undistorted), at
``style_width / painted_px`` world units per pixel: ``style_width`` the world width the method gives
the style image (``style_world_width``), ``painted_px`` the width in pixels the quilting painter
paints it at on that object (``painted_width``: the style's own width, capped at ``style_pixels``
and at ``texel_fraction`` of the object's texel density). Every method of a style is read at the
default's ``painted_px`` for the object, so its patches compare with one painted style.

``vocabulary.py`` maps each patch of the views to the painted style; ``lattice.py`` gives the
autocorrelation peak over crops a quarter of the painted width. The reference values of the
painting itself (the painted style read as a view of itself) come with every style
(``StyleReference``).
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass, field

import numpy as np

from . import lattice, vocabulary
from .imageops import resize

LARGE_PROP = 0.1  # a prop whose surface is more than this share of the scene's is checked on its own
#: The scene's largest lattice peak counts objects with at least this many crops: the median over a
#: few crops is noise (a random field's crops spread 0-0.45), and a lattice shows on a large surface.
MIN_CROPS = 16


def painted_width(style_shape, style_scale: float, quilting: dict, density: float | None) -> int:
    """Pixels across the style as the quilting painter paints it on an object of texel ``density``
    (texels per world unit; None: not capped by it): min(style width, ``style_pixels``,
    ``texel_fraction`` * density * style_scale)."""
    width = float(style_shape[1])
    width = min(width, float(quilting.get("style_pixels", 256)))
    if density:
        width = min(width, float(quilting.get("texel_fraction", 1.0)) * density * style_scale)
    return max(32, round(width))


def texel_density(mesh, resolution: int) -> float:
    """Texels per world unit a UV layout at ``resolution`` gives the mesh (sqrt of UV over world area)."""
    p = np.asarray(mesh.points, np.float64)[mesh.triangles]
    world = np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), axis=1).sum() / 2
    uv = np.asarray(mesh.uv.corners, np.float64) * resolution
    e1, e2 = uv[:, 1] - uv[:, 0], uv[:, 2] - uv[:, 0]
    texels = np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]).sum() / 2
    return float(np.sqrt(texels / world)) if world > 0 and texels > 0 else 1.0


def style_world_width(method: str, textured, style_scale: float, triplanar_width: float) -> float:
    """The world width the method gives the style image on this object: the run's style scale
    (a stylize method), the triplanar width, or the width the object's texture spans (pasted)."""
    if method == "triplanar":
        return triplanar_width
    if method == "pasted":
        side = textured.texture.shape[1]
        return side / texel_density(textured.mesh, side)
    return style_scale


def object_density(textured) -> float:
    """The texel density a stylize result reports for its texture, else its own."""
    texels = getattr(textured.result, "texels", None) or {}
    if texels.get("density"):
        return float(texels["density"])
    return texel_density(textured.mesh, textured.texture.shape[1])


def surface_area(mesh) -> float:
    p = np.asarray(mesh.points, np.float64)[mesh.triangles]
    return float(np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), axis=1).sum() / 2)


# ------------------------------------------------------------------------------------ the style


@dataclass
class StyleReference:
    """The style as painted at one width, with everything the measures need of it."""

    painted: np.ndarray
    index: vocabulary.StylePatchIndex
    cells: vocabulary.StyleCells
    side: int  # crop side of the lattice measure: a quarter of the painted width
    radius: float  # the style's own mark size (``lattice.mark_radius``)
    own_peak: float  # the painting's own lattice peak
    own_reuse: float  # the painting's own reuse
    own_vocabulary: dict


_REFERENCES: dict[tuple, StyleReference] = {}


def style_reference(style: np.ndarray, width: int, subjects=(), *, seed: int = 0) -> StyleReference:
    """The painted style of ``width`` pixels and its reference values (cached per image and width)."""
    digest = hashlib.sha1(np.ascontiguousarray(style).tobytes()).hexdigest()
    key = (digest, style.shape, int(width), tuple(s.box for s in subjects), seed)
    if key not in _REFERENCES:
        h, w = style.shape[:2]
        painted = resize(style, max(8, round(h * width / w)), int(width)) if w != width else np.asarray(style)
        index = vocabulary.StylePatchIndex(painted, seed=seed)
        cells = vocabulary.style_cells(*painted.shape[:2], subjects)
        side = max(16, round(width / 4))
        radius = lattice.mark_radius(painted, side)
        own = vocabulary.style_usage(index, painted)
        _REFERENCES[key] = StyleReference(
            painted=painted,
            index=index,
            cells=cells,
            side=side,
            radius=radius,
            own_peak=lattice.style_peak(painted, side, radius),
            own_reuse=vocabulary.reuse(own)["reuse"],
            own_vocabulary=vocabulary.vocabulary_summary(own.counts(cells), cells),
        )
    return _REFERENCES[key]


# ------------------------------------------------------------------------------------ objects


@dataclass
class ObjectPainted:
    prim: str
    surface: float  # world area of the mesh
    usage: vocabulary.Usage
    peak: float  # lattice peak (median over crops)
    crops: int
    reuse: dict
    seconds: dict = field(default_factory=dict)


def measure_object(textured, ref: StyleReference, pixel: float, *, projected: bool = False) -> ObjectPainted:
    """One object's painted-scale measures, its views at ``pixel`` world units per pixel. With
    ``projected`` the views show not its texture but the painted style projected triplanar at the
    same scale (``methods.triplanar`` at each pixel's point and shading normal, the painted style
    spanning ``pixel * painted width``): the reference of a projection that tiles the style, sharp
    at any object size (nothing is baked)."""
    import time

    from .leakage import ortho_views
    from .methods import triplanar

    t0 = time.perf_counter()
    views = ortho_views(textured.mesh, textured.texture, pixel, nearest_only=True, normals=projected)
    views = [v for v in views if v.valid.any()]
    if projected:
        width = pixel * ref.painted.shape[1]
        for v in views:
            colour = triplanar(v.points[v.valid], v.normals[v.valid], ref.painted, width, textured.mesh.up_axis)
            v.image = np.zeros_like(v.image)
            v.image[v.valid] = colour
    images, masks = [v.image for v in views], [v.valid for v in views]
    area = float(sum(v.valid.sum() * v.pixel**2 for v in views))
    t1 = time.perf_counter()
    used = vocabulary.usage(ref.index, images, masks, area)
    t2 = time.perf_counter()
    peak, count = lattice.lattice_peak(images, masks, ref.side, ref.radius)
    t3 = time.perf_counter()
    seconds = {"views": t1 - t0, "vocabulary": t2 - t1, "lattice": t3 - t2}
    return ObjectPainted(
        textured.mesh.prim_path, surface_area(textured.mesh), used, peak, count, vocabulary.reuse(used), seconds
    )


def summary(objects: list[ObjectPainted], ref: StyleReference) -> dict:
    """The scene's and every object's numbers (JSON-ready)."""
    cells = ref.cells
    scene = vocabulary.vocabulary_summary(vocabulary.pooled_shares([o.usage for o in objects], cells), cells)
    total_surface = sum(o.surface for o in objects) or 1.0
    per_object = {}
    for o in objects:
        entry = vocabulary.vocabulary_summary(o.usage.counts(cells), cells)
        entry.update(surface_share=o.surface / total_surface, peak=o.peak, crops=o.crops, **o.reuse)
        entry["shares"] = (o.usage.counts(cells) / max(1, len(o.usage.centres))).round(4).tolist()
        per_object[o.prim] = entry
    large = [e["evenness"] for e in per_object.values() if e["surface_share"] > LARGE_PROP]
    peaks = [o.peak for o in objects if math.isfinite(o.peak) and o.crops >= MIN_CROPS]
    reuses = [o.reuse["reuse"] for o in objects if math.isfinite(o.reuse["reuse"])]
    seconds = {k: sum(o.seconds.get(k, 0.0) for o in objects) for k in ("views", "vocabulary", "lattice")}
    return {
        "scene": scene,
        "scene_shares": vocabulary.pooled_shares([o.usage for o in objects], cells).round(4).tolist(),
        "large_evenness_min": float(min(large)) if large else math.nan,
        "peak_max": float(max(peaks)) if peaks else math.nan,
        "peak_median": float(np.median(peaks)) if peaks else math.nan,
        "reuse_max": float(max(reuses)) if reuses else math.nan,
        "objects": per_object,
        "kept_cells": cells.kept.astype(int).tolist(),
        "seconds": seconds,
    }


def reference_summary(ref: StyleReference) -> dict:
    """The painting's own values, the row every method is read beside."""
    return {
        "scene": ref.own_vocabulary,
        "peak": ref.own_peak,
        "reuse": ref.own_reuse,
        "painted_px": int(ref.painted.shape[1]),
        "crop_px": ref.side,
        "mark_radius_px": ref.radius,
    }


# ------------------------------------------------------------------------------------ a benchmark's table

STYLIZE = ("default", "previous", "sliced-wasserstein")


class PaintedBench:
    """The painted-scale measures of every method of one style, and the style's reference rows:
    ``painting`` (the painted style read as a view of itself) and ``projection`` (the painted style
    projected triplanar at the painter's own scale on every object, rendered directly). Every method
    reads an object at the painted width the default run paints it at (``painted_width`` of that
    run's texel density), or, before any stylize run, at the style's own capped width."""

    def __init__(self, style: np.ndarray, style_path, *, style_scale: float, triplanar_width: float, quilting: dict):
        from .painting_subjects import painting_subjects

        self.style = np.asarray(style, np.float32)
        self.subjects = painting_subjects(style_path)
        self.style_scale = style_scale
        self.triplanar_width = triplanar_width
        self.quilting = quilting
        self.widths: dict[str, int] = {}  # prim -> painted width, from the first stylize method

    def _width(self, method: str, textured) -> int:
        prim = textured.mesh.prim_path
        if method in STYLIZE and prim not in self.widths:
            self.widths[prim] = self._painted(object_density(textured))
        return self.widths.get(prim, self._painted(None))

    def _painted(self, density: float | None) -> int:
        return painted_width(self.style.shape, self.style_scale, self.quilting, density)

    def _ref(self, width: int) -> StyleReference:
        return style_reference(self.style, width, self.subjects)

    def measure(self, method: str, textured: list, *, projected: bool = False) -> dict:
        """One row: ``summary`` of the method's objects (``projected``: of the projection row)."""
        objects, widths = [], []
        for t in textured:
            width = self._width("default" if projected else method, t)
            widths.append(width)
            world = (
                self.style_scale if projected else style_world_width(method, t, self.style_scale, self.triplanar_width)
            )
            objects.append(measure_object(t, self._ref(width), world / width, projected=projected))
        ref = self._ref(int(np.median(widths)) if widths else self._painted(None))
        out = summary(objects, ref)
        out["painted_px"] = {o.prim: w for o, w in zip(objects, widths, strict=True)}
        return out

    def reference(self) -> dict:
        widths = list(self.widths.values()) or [self._painted(None)]
        return reference_summary(self._ref(int(np.median(widths))))


def painted_ratios(rows: dict[str, dict], reference: dict) -> dict[str, dict[str, float]]:
    """Per method of one style: its largest lattice peak and reuse over the painting's own and over
    the projection's (``rows`` by method, the ``projection`` row among them)."""
    projection = rows.get("projection")
    out = {}
    for method, row in rows.items():
        if method == "projection":
            continue
        r = {"peak/own": row["peak_max"] / reference["peak"] if reference["peak"] > 0 else math.inf}
        if projection is not None:
            r["peak/projection"] = row["peak_max"] / max(projection["peak_max"], 1e-9)
            r["reuse/projection"] = row["reuse_max"] / max(projection["reuse_max"], 1e-9)
        out[method] = r
    return out


def format_painted(table: list[dict]) -> str:
    """The painted-scale table: a row per style and method (and per style its reference rows)."""
    head = (
        f"{'style':14s} {'method':12s} {'even':>5s} {'busy8':>5s} {'low½':>5s} {'top3':>5s} {'subj':>5s}"
        f" {'prop≥':>5s} {'peak':>5s} {'p/own':>5s} {'p/prj':>5s} {'reuse':>5s} {'r/prj':>5s}"
    )
    lines = [
        "painted-scale measures: vocabulary over the style's 8x8 grid without its subject's cells (even: evenness,",
        "busy8: share of the busiest eighth of the cells, low½ / top3: of the lower half / the top three rows, subj:",
        "share of matches in subject cells, prop≥: lowest evenness of a prop over a tenth of the surface); lattice",
        "(peak: the largest per-object median off-centre ACF peak; p/own, p/prj: over the painting's own and the",
        "projection's); reuse (the largest per-object; r/prj: over the projection's)",
        head,
        "-" * len(head),
    ]

    def f(v) -> str:
        return f"{v:5.2f}" if isinstance(v, int | float) and math.isfinite(v) else "    -"

    for row in table:
        s = row["scene"]
        ratio = row.get("ratios", {})
        lines.append(
            f"{row['style'][:14]:14s} {row['method'][:12]:12s} {f(s['evenness'])} {f(s['busiest'])}"
            f" {f(s['lower_half'])} {f(s['top_rows'])} {f(s['subject'])} {f(row.get('large_evenness_min'))}"
            f" {f(row.get('peak_max'))}"
            f" {f(ratio.get('peak/own'))} {f(ratio.get('peak/projection'))} {f(row.get('reuse_max'))}"
            f" {f(ratio.get('reuse/projection'))}"
        )
    return "\n".join(lines)


def format_objects(table: list[dict]) -> str:
    """Per object of each row: evenness, lattice peak and reuse."""
    lines = ["per object: evenness / lattice peak / reuse (props over a tenth of the surface marked *)"]
    for row in table:
        if "objects" not in row:
            continue
        cells = []
        for prim, o in row["objects"].items():
            mark = "*" if o["surface_share"] > LARGE_PROP else ""
            name = prim.rsplit("/", 1)[-1]
            cells.append(f"{name}{mark} {o['evenness']:.2f}/{o['peak']:.2f}/{o['reuse']:.1f}")
        lines.append(f"{row['style'][:14]:14s} {row['method'][:12]:12s} " + "  ".join(cells))
    return "\n".join(lines)
