"""Per-object style image and prompts, from the StyleTexAPI attributes and the command line.

Precedence, per object (a value authored on an ancestor applies to the meshes under it, the
nearest wins):

- style image: ``styletex:style`` (resolved by USD's resolver relative to the layer that authored
  it) > the first ``--style PATTERN=IMAGE`` whose glob matches the prim path > the default
  ``--style IMAGE``; none of them is a UsageError naming the prim;
- content prompt y_ref: ``styletex:styleContent`` > ``--style-content`` when the object uses the
  default style image > "";
- prompt y: ``styletex:prompt`` > ``--prompt`` template with ``{name}`` (the prim name made
  readable; a generic name such as "submesh" or "geo/shape" gives way to the nearest ancestor's) and
  ``{style}`` (``--style-prompt``, or the style image's stem made readable + " style").
"""

from __future__ import annotations

import fnmatch
import functools
import re
import string
from dataclasses import dataclass
from pathlib import Path

from ..datatypes import MeshData, ObjectPrompts
from ..errors import InputError, UsageError
from .schema import PROMPT, STYLE, STYLE_CONTENT, InheritedLookup, register_schema

register_schema()

TEMPLATE_FIELDS = ("name", "style")


@dataclass(frozen=True)
class ObjectSettings:
    style_path: Path
    content_prompt: str
    prompts: ObjectPrompts
    style_source: str = "default"  # "schema:<prim>", "override:<pattern>" or "default" (informative)


@functools.lru_cache(maxsize=4096)
def readable_name(name: str) -> str:
    """A prim or file name as words: "WoodenBarrel_01" -> "wooden barrel 01", "ink_wash" -> "ink wash".

    Splits at ``_``, ``-``, ``.``, spaces and camelCase boundaries (an acronym stays whole:
    "HTTPServer" -> "http server"); letters and digits next to each other stay together ("4wd").
    """
    spaced = _SEPARATORS.sub(" ", name)
    spaced = _CAMEL.sub(" ", spaced)
    spaced = _ACRONYM.sub(" ", spaced)
    return " ".join(spaced.lower().split())


_SEPARATORS = re.compile(r"[_\-.\s]+")
_CAMEL = re.compile(r"(?<=[a-z0-9])(?=[A-Z])")
_ACRONYM = re.compile(r"(?<=[A-Z])(?=[A-Z][a-z])")


def style_words(style_path: Path) -> str:
    """The default {style} words of a style image: its stem made readable + " style"."""
    return f"{readable_name(Path(style_path).stem)} style"


def check_template(prompt_template: str) -> None:
    """UsageError naming --prompt when the template uses a field other than {name} and {style}."""
    try:
        fields = [f for _, f, _, _ in string.Formatter().parse(prompt_template) if f is not None]
    except ValueError as exc:
        raise UsageError(
            f"--prompt {prompt_template!r} is not a valid template ({exc}); use fields "
            "{name} and {style}, and write literal braces as {{ and }}."
        ) from None
    for field_name in fields:
        base = re.split(r"[.\[]", field_name, maxsplit=1)[0]
        if base not in TEMPLATE_FIELDS:
            shown = "{" + field_name + "}" if field_name else "{}"
            raise UsageError(
                f"--prompt {prompt_template!r} uses {shown}; the fields are {{name}} and "
                "{style} (write literal braces as {{ and }})."
            )


@dataclass(frozen=True)
class ObjectText:
    """What resolve_object_texts finds for one object, free of torch-importing types."""

    name: str
    prompt: str
    content_prompt: str
    style_path: Path
    style_source: str


def resolve_object_settings(
    stage,
    objects: list[MeshData],
    *,
    default_style: Path | None,
    style_overrides: list[tuple[str, Path]] | None = None,
    default_content: str = "",
    prompt_template: str = "{name}, {style}",
    style_prompt: str | None = None,
) -> dict[str, ObjectSettings]:
    """The style image, content prompt and prompts of every object, keyed by prim path."""
    texts = resolve_object_texts(
        stage,
        objects,
        default_style=default_style,
        style_overrides=style_overrides,
        default_content=default_content,
        prompt_template=prompt_template,
        style_prompt=style_prompt,
    )
    return {
        path: ObjectSettings(
            style_path=t.style_path,
            content_prompt=t.content_prompt,
            prompts=ObjectPrompts(name=t.name, prompt=t.prompt, content_prompt=t.content_prompt),
            style_source=t.style_source,
        )
        for path, t in texts.items()
    }


def resolve_object_texts(
    stage,
    objects: list[MeshData],
    *,
    default_style: Path | None,
    style_overrides: list[tuple[str, Path]] | None = None,
    default_content: str = "",
    prompt_template: str = "{name}, {style}",
    style_prompt: str | None = None,
    lookup: InheritedLookup | None = None,
) -> dict[str, ObjectText]:
    """The texts :func:`resolve_object_settings` groups into ObjectPrompts, with where each style came
    from (``inspect`` shows them). ``lookup``: an ``InheritedLookup`` of the same stage kept across
    calls (``inspect`` asks again per object when one has no style), so ancestors are read once."""
    check_template(prompt_template)
    overrides = [(pattern, Path(image)) for pattern, image in style_overrides or []]
    default_style = Path(default_style) if default_style is not None else None
    default_resolved = _absolute(default_style) if default_style is not None else None
    texts: dict[str, ObjectText] = {}
    lookup = InheritedLookup() if lookup is None else lookup
    for mesh in objects:
        prim = stage.GetPrimAtPath(mesh.prim_path)
        if not prim:
            raise UsageError(f"<{mesh.prim_path}> is not on the stage; scan this stage again.")
        style_path, source = _style_for(prim, mesh.prim_path, default_style, overrides, lookup)

        attr, content = lookup.get(prim, STYLE_CONTENT)
        if attr is not None and content is not None:
            content_prompt = str(content)
        elif default_resolved is not None and (
            style_path is default_style or _absolute(style_path) == default_resolved
        ):
            content_prompt = default_content or ""
        else:
            content_prompt = ""

        name = object_name(mesh.prim_path)
        attr, authored_prompt = lookup.get(prim, PROMPT)
        if attr is not None and authored_prompt:
            prompt = str(authored_prompt)
        else:
            prompt = fill_template(prompt_template, name, style_prompt if style_prompt else style_words(style_path))
        texts[mesh.prim_path] = ObjectText(
            name=name, prompt=prompt, content_prompt=content_prompt, style_path=style_path, style_source=source
        )
    return texts


def fill_template(prompt_template: str, name: str, style: str) -> str:
    try:
        return prompt_template.format(name=name, style=style)
    except (KeyError, IndexError, AttributeError, ValueError) as exc:
        raise UsageError(
            f"--prompt {prompt_template!r} cannot be filled ({type(exc).__name__}: "
            f"{exc}); use the fields {{name}} and {{style}}."
        ) from None


# Prim names that say nothing about the object ("submesh", "geo/shape", "Mesh_0"): the prompt
# takes the nearest ancestor's name instead.
GENERIC_NAMES = {
    "mesh",
    "submesh",
    "geo",
    "geom",
    "geometry",
    "shape",
    "model",
    "object",
    "obj",
    "poly",
    "polysurface",
    "default",
    "node",
    "render",
    "proxy",
    "lod",
}


_TRAILING_NUMBER = re.compile(r"[\s\d]+$")


def object_name(prim_path: str) -> str:
    """The readable name used for {name}: the prim's name, or when that is generic the nearest
    ancestor's that is not ("/Props/WoodenBarrel_01/geo/mesh" -> "wooden barrel 01")."""
    parts = [p for p in prim_path.split("/") if p]
    for part in reversed(parts):
        words = readable_name(part)
        if _TRAILING_NUMBER.sub("", words) not in GENERIC_NAMES:
            return words
    return readable_name(parts[-1]) if parts else ""


def _style_for(
    prim, prim_path: str, default_style: Path | None, overrides: list[tuple[str, Path]], lookup: InheritedLookup
) -> tuple[Path, str]:
    attr, value = lookup.get(prim, STYLE)
    if attr is not None and value is not None and getattr(value, "path", ""):
        owner = str(attr.GetPrim().GetPath())
        resolved = getattr(value, "resolvedPath", "") or ""
        if not resolved:
            layer = _authoring_layer(attr)
            raise InputError(
                f"<{owner}> styletex:style @{value.path}@ does not resolve"
                f"{f' relative to @{layer}@' if layer else ''}; fix the path (it is "
                "relative to the layer that authors it) or remove the attribute."
            )
        return Path(resolved), f"schema:{owner}"
    for pattern, image in overrides:
        if fnmatch.fnmatchcase(prim_path, pattern):
            return image, f"override:{pattern}"
    if default_style is not None:
        return default_style, "default"
    raise UsageError(
        f"<{prim_path}> has no style image: give --style IMAGE, --style 'PATTERN=IMAGE' "
        "matching it, or author styletex:style on it or an ancestor."
    )


def _authoring_layer(attr) -> str:
    for spec in attr.GetPropertyStack():
        if spec.HasDefaultValue():
            return spec.layer.realPath or spec.layer.identifier
    return ""


@functools.lru_cache(maxsize=256)
def _absolute(path: Path | None) -> Path | None:
    if path is None:
        return None
    try:
        return Path(path).expanduser().resolve()
    except OSError:
        return Path(path).absolute()
