"""Find every mesh of a stage the tool would texture, and read each into a ``MeshData``.

One pass over the stage (instance proxies included), carrying visibility and purpose down the
namespace so each prim costs two attribute reads, not a walk to the root. Every ``UsdGeom.Mesh`` is
either extracted or skipped with a reason; other gprims (Cube, Sphere...) are reported as "not a
mesh"; meshes whose topology cannot be a mesh are listed in ``Scan.invalid`` so that the run can
fail those objects alone.

``inspect`` reads summaries (``geometry=False``): a sound mesh is checked straight on USD's arrays
(:func:`_quick_summary`), so a sound scene is inspected without numpy ever being imported; a mesh
that check flags is read again the full way, which says exactly what is wrong.

Instancing: meshes inside a prototype are read once, through the first instance (sorted by path);
the other instance proxies are skipped as "textured through its prototype". Every prototype mesh
is offered, with or without UVs, however many share a prototype and however deeply instances nest:
the output reaches them through a class per prototype, in the output layer, that every instance
inherits (``scene/instancing.py``).
"""

from __future__ import annotations

import fnmatch
import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from pxr import Usd, UsdGeom, UsdShade, Vt  # this module is only imported by commands that read USD

from ..datatypes import MeshData, Subset
from ..errors import MeshError
from .primvars import UVSummary, choose_uv, read_uv_set
from .schema import SKIP, InheritedLookup, register_schema
from .stage_io import add_usd_warning, captured_usd_diagnostics, stage_warnings, usd_error_summary

if TYPE_CHECKING:  # numpy is imported where arrays are made: see the module docstring
    import numpy as np

register_schema()


@dataclass
class Scan:
    objects: list[MeshData] = field(default_factory=list)
    skipped: list[tuple[str, str]] = field(default_factory=list)  # (prim path, reason)
    warnings: list[str] = field(default_factory=list)
    # Meshes that cannot be textured at all (bad topology): (prim path, one-line error). The run
    # records them as failed objects; the rest of the scene goes on.
    invalid: list[tuple[str, str]] = field(default_factory=list)
    up_axis: str = "Y"
    meters_per_unit: float = 0.01


@dataclass
class SubsetSummary:
    path: str
    family: str
    triangle_count: int


@dataclass
class MeshSummary:
    """What ``inspect`` shows of a mesh, read by ``scan_stage(geometry=False)``: the same verdicts
    (skips, invalid topology, usable UVs, subsets, instancing) without triangulating, transforming
    points or flattening UVs. ``triangle_count`` is what the triangulation would produce."""

    prim_path: str
    name: str
    triangle_count: int
    face_vertex_count: int
    uv: UVSummary | None
    subsets: list[SubsetSummary]
    up_axis: str
    meters_per_unit: float
    instanced: bool = False
    instance_roots: list[str] = field(default_factory=list)
    prototype_key: str | None = None
    bound_material: str | None = None
    double_sided: bool = False
    warnings: list[str] = field(default_factory=list)


@dataclass
class _ProxyUse:
    """One instance proxy of a prototype mesh that passed the filters."""

    instance_root: str
    prim: object  # Usd.Prim (the proxy)


@dataclass
class _State:
    invisible: bool
    purpose: str  # computed purpose: default, render, proxy, guide
    inheritable: bool  # an authored purpose here or above decides it for prims below that author none


def scan_stage(
    stage,
    *,
    include: list[str] | None = None,
    exclude: list[str] | None = None,
    uv_name: str | None = None,
    time: float | None = None,
    geometry: bool = True,
) -> Scan:
    """Every texturable mesh of ``stage`` at ``time`` (None = the default time code).

    ``geometry=False`` (for ``inspect``) gives ``MeshSummary`` objects instead of ``MeshData``:
    the same objects, skips and invalid meshes, at a fraction of the cost on big scenes.
    """
    include = list(include or [])
    exclude = list(exclude or [])
    scan = Scan(
        up_axis=str(UsdGeom.GetStageUpAxis(stage)), meters_per_unit=float(UsdGeom.GetStageMetersPerUnit(stage))
    )
    scan.warnings.extend(stage_warnings(stage))
    time_code = Usd.TimeCode.Default() if time is None else Usd.TimeCode(float(time))
    reader = _MeshReader(time_code, UsdGeom.XformCache(time_code), uv_name, scan, geometry=geometry)

    # Entries keep the traversal order: a MeshData, or the key of a prototype mesh whose
    # instances are resolved after the traversal has seen them all.
    entries: list[MeshData | str] = []
    proxies: dict[str, list[_ProxyUse]] = {}

    predicate = Usd.TraverseInstanceProxies(Usd.PrimIsDefined & ~Usd.PrimIsAbstract)
    lookup = InheritedLookup(time_code)
    states: dict[object, _State] = {}
    root_state = _State(False, "default", False)
    with captured_usd_diagnostics() as captured:
        iterator = iter(Usd.PrimRange.Stage(stage, predicate))
        for prim in iterator:
            path = prim.GetPath()
            if not prim.IsActive():
                _report_inactive(prim, scan)
                iterator.PruneChildren()
                continue
            state = _state_of(prim, states.get(path.GetParentPath(), root_state), time_code)
            states[path] = state
            if not prim.IsA(UsdGeom.Gprim):
                continue
            path_text = str(path)
            if not prim.IsA(UsdGeom.Mesh):
                scan.skipped.append((path_text, f"not a mesh ({prim.GetTypeName()})"))
                continue
            reason = _filter_reason(prim, path_text, state, include, exclude, lookup)
            if reason is not None:
                scan.skipped.append((path_text, reason))
                continue
            if prim.IsInstanceProxy():
                key = str(prim.GetPrimInPrototype().GetPath())
                root = _instance_root(prim)
                if key not in proxies:
                    proxies[key] = []
                    entries.append(key)
                proxies[key].append(_ProxyUse(str(root.GetPath()), prim))
                continue
            mesh = reader.read(prim)
            if mesh is not None:
                entries.append(mesh)

        resolved = _resolve_instanced(stage, proxies, reader, scan)
        for entry in entries:
            mesh = resolved.get(entry) if isinstance(entry, str) else entry
            if mesh is not None:
                scan.objects.append(mesh)
    for line in captured.lines():
        add_usd_warning(scan.warnings, usd_error_summary(line))
    for mesh in scan.objects:
        scan.warnings.extend(mesh.warnings)
    return scan


def read_mesh(
    stage, prim_path: str, *, uv_name: str | None = None, time: float | None = None, xform_cache=None
) -> MeshData | None:
    """The mesh at ``prim_path`` (an instance proxy too) read whole, as ``stylize`` reads it:
    triangulated, its UV set flattened to corners. None when it is empty or invalid (``scan_stage``
    says why). ``inspect`` reads a mesh this way to tell whether its UV set is one ``stylize`` can
    texture through (overlapping islands are only seen on the triangles). ``xform_cache``: a
    ``UsdGeom.XformCache`` at the same time, kept by a caller reading many meshes (their ancestors'
    transforms are then computed once)."""
    time_code = Usd.TimeCode.Default() if time is None else Usd.TimeCode(float(time))
    scratch = Scan(
        up_axis=str(UsdGeom.GetStageUpAxis(stage)), meters_per_unit=float(UsdGeom.GetStageMetersPerUnit(stage))
    )
    prim = stage.GetPrimAtPath(prim_path)
    if not prim or not prim.IsA(UsdGeom.Mesh):
        return None
    xforms = UsdGeom.XformCache(time_code) if xform_cache is None else xform_cache
    return _MeshReader(time_code, xforms, uv_name, scratch).read(prim)


def _state_of(prim, parent: _State, time_code) -> _State:
    """Visibility and purpose of ``prim`` from its parent's, as UsdGeom computes them but
    incrementally: invisible is inherited; purpose follows ``Imageable.ComputePurposeInfo`` (the
    nearest authored purpose, the prim's own included, decides; none authored is "default")."""
    if not prim.IsA(UsdGeom.Imageable):
        return parent
    invisible = parent.invisible or prim.GetAttribute("visibility").Get(time_code) == UsdGeom.Tokens.invisible
    attr = prim.GetAttribute("purpose")
    if attr.HasAuthoredValue():
        return _State(invisible, str(attr.Get()), True)
    if parent.inheritable:
        return parent if invisible == parent.invisible else _State(invisible, parent.purpose, True)
    return parent if invisible == parent.invisible else _State(invisible, "default", False)


def _filter_reason(
    prim, path: str, state: _State, include: list[str], exclude: list[str], lookup: InheritedLookup
) -> str | None:
    if state.purpose in ("guide", "proxy"):
        return f"{state.purpose} purpose"
    if state.invisible:
        return "invisible"
    if include and not any(fnmatch.fnmatchcase(path, p) for p in include):
        return "not matched by --prim"
    if any(fnmatch.fnmatchcase(path, p) for p in exclude):
        return "excluded by --exclude"
    attr, value = lookup.get(prim, SKIP)
    if attr is not None and bool(value):
        owner = attr.GetPrim().GetPath()
        return "styletex:skip" if owner == prim.GetPath() else f"styletex:skip on <{owner}>"
    return None


def _report_inactive(prim, scan: Scan) -> None:
    if prim.IsA(UsdGeom.Gprim):
        scan.skipped.append((str(prim.GetPath()), "inactive"))
    elif prim.IsA(UsdGeom.Imageable):
        scan.skipped.append((str(prim.GetPath()), "inactive (nothing under it is loaded)"))


def _instance_root(prim):
    """The nearest ancestor of an instance proxy that is an instance (the instanceable prim)."""
    current = prim.GetParent()
    while current and not current.IsInstance():
        current = current.GetParent()
    return current


def _resolve_instanced(
    stage, proxies: dict[str, list[_ProxyUse]], reader: _MeshReader, scan: Scan
) -> dict[str, MeshData | None]:
    """One MeshData per prototype mesh, read through its first instance; skip records for the rest.

    ``instance_roots`` lists every instance (its nearest instanceable ancestor, an instance proxy
    itself when instances nest) that showed the mesh and passed the filters: those get the look.
    """
    meshes: dict[str, MeshData | None] = {}
    for key, uses in proxies.items():
        uses.sort(key=lambda use: use.instance_root)
        first = uses[0]
        mesh = reader.read(first.prim)
        if mesh is None:  # empty or invalid: already reported for the first instance
            meshes[key] = None
            for use in uses[1:]:
                scan.skipped.append(
                    (
                        str(use.prim.GetPath()),
                        f"instance proxy of <{first.prim.GetPath()}>, which is not textured (see its entry)",
                    )
                )
            continue
        root_prim = stage.GetPrimAtPath(first.instance_root)
        mesh.instanced = True
        mesh.instance_roots = sorted({use.instance_root for use in uses})
        # USD numbers prototypes (/__Prototype_N) differently from one opening to the next, so the
        # key names the prototype by its first instance root and the mesh's path inside it.
        relative = str(first.prim.GetPath().MakeRelativePath(root_prim.GetPath()))
        mesh.prototype_key = f"{first.instance_root}:{relative}"
        meshes[key] = mesh
        for use in uses[1:]:
            scan.skipped.append(
                (str(use.prim.GetPath()), f"instance proxy: textured through its prototype via <{mesh.prim_path}>")
            )
    return meshes


class _MeshReader:
    """Reads one mesh prim into MeshData at a time code, sharing one XformCache for the scan."""

    def __init__(self, time_code, xform_cache, uv_name: str | None, scan: Scan, *, geometry: bool = True) -> None:
        self.time_code = time_code
        self.xform_cache = xform_cache
        self.uv_name = uv_name
        self.scan = scan
        self.geometry = geometry

    def read(self, prim) -> MeshData | MeshSummary | None:
        """MeshData (MeshSummary without geometry), or None after recording the prim as skipped
        (empty) or invalid."""
        path = str(prim.GetPath())
        try:
            return self._read(prim, path)
        except MeshError as exc:
            self.scan.invalid.append((path, str(exc)))
            return None

    def _read(self, prim, path: str) -> MeshData | None:
        if not self.geometry:
            quick = _quick_summary(self, prim, path)
            if quick is not None:
                return quick
        import numpy as np

        from .triangulate import TopologyError, triangulate

        mesh = UsdGeom.Mesh(prim)
        t = self.time_code
        points_value = mesh.GetPointsAttr().Get(t)
        counts_value = mesh.GetFaceVertexCountsAttr().Get(t)
        indices_value = mesh.GetFaceVertexIndicesAttr().Get(t)
        if not counts_value or (not points_value and not indices_value):
            what = "no points" if not points_value else "no faces"
            self.scan.skipped.append((path, f"empty ({what})"))
            return None
        if not points_value:  # faces that index points which are not there: broken, not empty
            raise MeshError(
                f"<{path}>: {len(indices_value)} face-vertex indices but no points; fix the "
                "mesh in its source asset or exclude it with --exclude."
            )
        points = _array(points_value, np.float64, 2, path, "points")
        counts = _array(counts_value, np.int64, 1, path, "faceVertexCounts")
        indices = _array(indices_value if indices_value is not None else [], np.int64, 1, path, "faceVertexIndices")

        if not self.geometry:
            return self._summary(prim, mesh, path, points, counts, indices)
        matrix = self.xform_cache.GetLocalToWorldTransform(prim)
        world = np.asarray(matrix, dtype=np.float64)
        linear = world[:3, :3]
        mirrored = matrix.GetDeterminant3() < 0.0  # a mirroring transform flips the winding
        left_handed = mesh.GetOrientationAttr().Get(t) == UsdGeom.Tokens.leftHanded
        try:
            tri = triangulate(counts, indices, points, flip=bool(left_handed) != bool(mirrored))
        except TopologyError as exc:
            raise MeshError(
                f"<{path}>: bad topology: {exc}; fix the mesh in its source asset or exclude it with --exclude."
            ) from None
        _check_points_finite(points, indices, path)
        world_points = points @ linear + world[3, :3]
        if not np.isfinite(world_points).all() and not np.isfinite(world_points[np.unique(indices)]).all():
            raise MeshError(
                f"<{path}>: its world transform makes points infinite or NaN; fix the "
                "transform or exclude the prim with --exclude."
            )

        warnings: list[str] = []
        uv = None
        candidate, uv_warnings = choose_uv(prim, self.uv_name)
        warnings.extend(uv_warnings)
        if candidate is not None:
            uv, flatten_warnings = read_uv_set(
                candidate,
                t,
                point_count=points.shape[0],
                face_count=counts.size,
                face_vertex_count=indices.size,
                triangles=tri.triangles,
                corner_face_vertex=tri.corner_face_vertex,
                triangle_face=tri.triangle_face,
                prim_path=path,
            )
            warnings.extend(flatten_warnings)

        subsets = self._subsets(prim, path, tri.triangle_face, counts.size, warnings)
        material, _ = UsdShade.MaterialBindingAPI(prim).ComputeBoundMaterial()
        return MeshData(
            prim_path=path,
            name=prim.GetName(),
            points=world_points,
            triangles=tri.triangles,
            corner_face_vertex=tri.corner_face_vertex,
            triangle_face=tri.triangle_face,
            face_vertex_count=int(indices.size),
            uv=uv,
            subsets=subsets,
            up_axis=self.scan.up_axis,
            meters_per_unit=self.scan.meters_per_unit,
            bound_material=str(material.GetPath()) if material else None,
            double_sided=bool(mesh.GetDoubleSidedAttr().Get(t)),
            warnings=warnings,
        )

    def _summary(
        self, prim, mesh, path: str, points: np.ndarray, counts: np.ndarray, indices: np.ndarray
    ) -> MeshSummary:
        """The geometry-free twin of _read: every check that can fail runs on the same values."""
        import numpy as np

        from .triangulate import TopologyError, check_topology

        t = self.time_code
        try:
            check_topology(counts, indices, points.shape[0])
        except TopologyError as exc:
            raise MeshError(
                f"<{path}>: bad topology: {exc}; fix the mesh in its source asset or exclude it with --exclude."
            ) from None
        _check_points_finite(points, indices, path)
        world = np.asarray(self.xform_cache.GetLocalToWorldTransform(prim), dtype=np.float64)
        if not np.isfinite(world[:, :3]).all():  # the columns points go through
            raise MeshError(
                f"<{path}>: its world transform makes points infinite or NaN; fix the "
                "transform or exclude the prim with --exclude."
            )
        warnings: list[str] = []
        uv = None
        candidate, uv_warnings = choose_uv(prim, self.uv_name)
        warnings.extend(uv_warnings)
        if candidate is not None:
            uv, problems = read_uv_set(
                candidate,
                t,
                point_count=points.shape[0],
                face_count=counts.size,
                face_vertex_count=indices.size,
                triangles=None,
                corner_face_vertex=None,
                triangle_face=None,
                prim_path=path,
                face_vertex_indices=indices,
            )
            warnings.extend(problems)
        triangles_per_face = counts - 2
        subsets = []
        for subset_path, family, picked in self._face_subsets(prim, path, counts.size, warnings):
            faces = np.asarray(picked, dtype=np.int64)
            valid = np.unique(faces[(faces >= 0) & (faces < counts.size)])
            subsets.append(SubsetSummary(subset_path, family, int(triangles_per_face[valid].sum())))
        material, _ = UsdShade.MaterialBindingAPI(prim).ComputeBoundMaterial()
        return MeshSummary(
            prim_path=path,
            name=prim.GetName(),
            triangle_count=int(triangles_per_face.sum()),
            face_vertex_count=int(indices.size),
            uv=uv,
            subsets=subsets,
            up_axis=self.scan.up_axis,
            meters_per_unit=self.scan.meters_per_unit,
            bound_material=str(material.GetPath()) if material else None,
            double_sided=bool(mesh.GetDoubleSidedAttr().Get(t)),
            warnings=warnings,
        )

    def _face_subsets(self, prim, path: str, face_count: int, warnings: list[str]):
        """(path, family, face indices) of every face GeomSubset; warns about out-of-range faces."""
        for subset in UsdGeom.Subset.GetAllGeomSubsets(UsdGeom.Imageable(prim)):
            subset_path = str(subset.GetPath())
            if subset.GetElementTypeAttr().Get() != UsdGeom.Tokens.face:
                continue  # point/edge subsets carry no material
            faces = memoryview(subset.GetIndicesAttr().Get(self.time_code) or Vt.IntArray())
            if len(faces) and (min(faces) < 0 or max(faces) >= face_count):
                warnings.append(
                    f"<{subset_path}> lists faces outside the {face_count} faces of <{path}>; those are ignored"
                )
            yield subset_path, str(subset.GetFamilyNameAttr().Get() or ""), faces

    def _subsets(
        self, prim, path: str, triangle_face: np.ndarray, face_count: int, warnings: list[str]
    ) -> list[Subset]:
        import numpy as np

        subsets = []
        for subset_path, family, faces in self._face_subsets(prim, path, face_count, warnings):
            faces = np.asarray(faces, dtype=np.int64)
            triangles = np.flatnonzero(np.isin(triangle_face, faces)).astype(np.int64)
            subsets.append(Subset(path=subset_path, family=family, triangles=triangles))
        return subsets


def _check_points_finite(points: np.ndarray, indices: np.ndarray, path: str) -> None:
    """MeshError when a point the faces use is NaN/inf. Only used points matter; the common
    all-finite case costs one pass."""
    import numpy as np

    if not np.isfinite(points).all() and not np.isfinite(points[np.unique(indices)]).all():
        raise MeshError(
            f"<{path}>: points hold NaN or infinite values; fix the mesh in its source "
            "asset or exclude it with --exclude."
        )


def _array(value, dtype, ndim: int, path: str, name: str) -> np.ndarray:
    """A topology attribute as a numpy array of the expected shape, or MeshError naming its type."""
    import numpy as np

    try:
        raw = np.asarray(value)
    except (TypeError, ValueError):
        raw = None
    ok = (
        raw is not None
        and raw.ndim == ndim
        and (ndim == 1 or raw.shape[1] == 3)
        and (raw.dtype.kind in ("iu" if dtype == np.int64 else "fiu") or raw.size == 0)
    )
    if not ok:
        need = "an array of 3-vectors" if ndim == 2 else "an int array"
        raise MeshError(
            f"<{path}>: {name} holds a {type(value).__name__} value where {need} is "
            "needed; fix the mesh in its source asset or exclude it with --exclude."
        )
    return raw.astype(dtype, copy=False)


# What a quick summary reads without numpy: USD's own arrays, seen through the buffer protocol.
_POINT_ARRAYS = (Vt.Vec3fArray, Vt.Vec3dArray)
_UV_ARRAYS = (Vt.Vec2fArray, Vt.Vec2dArray)


def _quick_summary(reader: _MeshReader, prim, path: str) -> MeshSummary | None:
    """The summary of a sound mesh, checked straight on USD's arrays; None when any check of
    ``_MeshReader._summary`` could fail (or the values are of an unusual type), so that the mesh is
    read the full way, which reports it exactly. A scene of many small meshes is inspected this
    way in a fraction of the time, and without numpy."""
    t = reader.time_code
    counts = prim.GetAttribute("faceVertexCounts").Get(t)
    indices = prim.GetAttribute("faceVertexIndices").Get(t)
    points = prim.GetAttribute("points").Get(t)
    if not (
        isinstance(counts, Vt.IntArray)
        and isinstance(indices, Vt.IntArray)
        and isinstance(points, _POINT_ARRAYS)
        and len(counts)
        and len(indices)
        and len(points)
    ):
        return None  # empty, or not the usual types: the full read says what it is
    counts, indices = memoryview(counts), memoryview(indices)
    faces, corners = len(counts), len(indices)
    if min(counts) < 3 or sum(counts) != corners or min(indices) < 0 or max(indices) >= len(points):
        return None  # bad topology
    if not _finite(points):
        return None
    world = memoryview(reader.xform_cache.GetLocalToWorldTransform(prim)).cast("B").cast("d")  # row-major 4x4
    if not math.isfinite(sum(world[0::4]) + sum(world[1::4]) + sum(world[2::4])):  # the columns points go through
        return None
    candidate, warnings = choose_uv(prim, reader.uv_name)
    uv = None
    if candidate is not None:
        uv = _quick_uv(candidate, t, faces=faces, corners=corners, points=len(points), indices=indices)
        if uv is None:
            return None
    subsets = []
    for subset_path, family, picked in reader._face_subsets(prim, path, faces, warnings):
        valid = {f for f in picked if 0 <= f < faces}
        subsets.append(SubsetSummary(subset_path, family, sum(counts[f] for f in valid) - 2 * len(valid)))
    material, _ = UsdShade.MaterialBindingAPI(prim).ComputeBoundMaterial()
    return MeshSummary(
        prim_path=path,
        name=prim.GetName(),
        triangle_count=sum(counts) - 2 * faces,
        face_vertex_count=corners,
        uv=uv,
        subsets=subsets,
        up_axis=reader.scan.up_axis,
        meters_per_unit=reader.scan.meters_per_unit,
        bound_material=str(material.GetPath()) if material else None,
        double_sided=bool(prim.GetAttribute("doubleSided").Get(t)),
        warnings=warnings,
    )


def _quick_uv(candidate, time, *, faces: int, corners: int, points: int, indices: memoryview) -> UVSummary | None:
    """The UV primvar's summary when ``primvars.read_uv_set`` would surely take it: not indexed, the
    element count its interpolation needs, finite, and not one value everywhere; else None."""
    attr = candidate.primvar.GetAttr()
    interpolation = str(attr.GetMetadata("interpolation") or UsdGeom.Tokens.constant)
    expected = {"faceVarying": corners, "vertex": points, "varying": points, "uniform": faces}.get(interpolation)
    values = attr.Get(time)
    if expected is None or not isinstance(values, _UV_ARRAYS) or len(values) != expected:
        return None  # constant, unknown or a wrong count: the full read warns
    if _has_value(attr.GetPrim(), attr.GetName() + ":indices"):
        return None  # indexed values: the full read checks the indices
    if interpolation in ("vertex", "varying") and len(set(indices)) != points:
        return None  # some points unused: only the used values count, the full read picks them
    if not _finite(values):
        return None
    flat = memoryview(values).cast("B").cast(memoryview(values).format)
    s, t_ = flat[0::2], flat[1::2]
    if min(s) == max(s) and min(t_) == max(t_):
        return None  # one value everywhere (all zero, say): the full read warns
    return UVSummary(candidate.name, interpolation, f"existing:{candidate.name}")


def _has_value(prim, name: str) -> bool:
    attr = prim.GetAttribute(name)
    return bool(attr) and attr.HasValue()


def _finite(array) -> bool:
    """Whether every number of a float VtArray is finite: NaN and inf make the sum non-finite (a
    sum that overflows only sends the mesh the full way)."""
    view = memoryview(array)
    return math.isfinite(sum(view.cast("B").cast(view.format)))
