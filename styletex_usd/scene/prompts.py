"""Per-object style image and prompts, from the StyleTexAPI attributes and the command line.

Precedence, per object (a value authored on an ancestor applies to the meshes under it, the
nearest wins):

- style image: ``styletex:style`` (resolved by USD's resolver relative to the layer that authored
  it) > the first ``--style PATTERN=IMAGE`` whose glob matches the prim path > the default
  ``--style IMAGE``; none of them is a UsageError naming the prim;
- content prompt y_ref: ``styletex:styleContent`` > ``--style-content`` when the object uses the
  default style image > "";
- prompt y: ``styletex:prompt`` > ``--prompt`` template with ``{name}`` (the prim name made
  readable) and ``{style}`` (``--style-prompt``, or the style image's stem made readable + " style").
"""

from __future__ import annotations

import fnmatch
import re
import string
from dataclasses import dataclass
from pathlib import Path

from ..errors import InputError, UsageError
from ..guidance.base import ObjectPrompts
from ..scene.mesh_data import MeshData
from .schema import PROMPT, STYLE, STYLE_CONTENT, inherited_attribute, register_schema

register_schema()

TEMPLATE_FIELDS = ("name", "style")


@dataclass(frozen=True)
class ObjectSettings:
    style_path: Path
    content_prompt: str
    prompts: ObjectPrompts
    style_source: str = "default"  # "schema:<prim>", "override:<pattern>" or "default" (informative)


def readable_name(name: str) -> str:
    """A prim or file name as words: "WoodenBarrel_01" -> "wooden barrel 01", "ink_wash" -> "ink wash".

    Splits at ``_``, ``-``, ``.``, spaces and camelCase boundaries (an acronym stays whole:
    "HTTPServer" -> "http server"); letters and digits next to each other stay together ("4wd").
    """
    spaced = re.sub(r"[_\-.\s]+", " ", name)
    spaced = re.sub(r"(?<=[a-z0-9])(?=[A-Z])", " ", spaced)
    spaced = re.sub(r"(?<=[A-Z])(?=[A-Z][a-z])", " ", spaced)
    return " ".join(spaced.lower().split())


def style_words(style_path: Path) -> str:
    """The default {style} words of a style image: its stem made readable + " style"."""
    return f"{readable_name(Path(style_path).stem)} style"


def check_template(prompt_template: str) -> None:
    """UsageError naming --prompt when the template uses a field other than {name} and {style}."""
    try:
        fields = [f for _, f, _, _ in string.Formatter().parse(prompt_template) if f is not None]
    except ValueError as exc:
        raise UsageError(f"--prompt {prompt_template!r} is not a valid template ({exc}); use fields "
                         "{name} and {style}, and write literal braces as {{ and }}.") from None
    for field_name in fields:
        base = re.split(r"[.\[]", field_name, maxsplit=1)[0]
        if base not in TEMPLATE_FIELDS:
            shown = "{" + field_name + "}" if field_name else "{}"
            raise UsageError(f"--prompt {prompt_template!r} uses {shown}; the fields are {{name}} and "
                             "{style} (write literal braces as {{ and }}).")


def resolve_object_settings(stage, objects: list[MeshData], *, default_style: Path | None,  # noqa: ANN001
                            style_overrides: list[tuple[str, Path]] | None = None,
                            default_content: str = "", prompt_template: str = "{name}, {style}",
                            style_prompt: str | None = None) -> dict[str, ObjectSettings]:
    """The style image, content prompt and prompts of every object, keyed by prim path."""
    check_template(prompt_template)
    overrides = list(style_overrides or [])
    default_resolved = _absolute(default_style) if default_style is not None else None
    settings: dict[str, ObjectSettings] = {}
    for mesh in objects:
        prim = stage.GetPrimAtPath(mesh.prim_path)
        if not prim:
            raise UsageError(f"<{mesh.prim_path}> is not on the stage; scan this stage again.")
        style_path, source = _style_for(prim, mesh.prim_path, default_style, overrides)

        attr, content = inherited_attribute(prim, STYLE_CONTENT)
        if attr is not None and content is not None:
            content_prompt = str(content)
        elif default_resolved is not None and _absolute(style_path) == default_resolved:
            content_prompt = default_content or ""
        else:
            content_prompt = ""

        name = readable_name(mesh.name)
        attr, authored_prompt = inherited_attribute(prim, PROMPT)
        if attr is not None and authored_prompt:
            prompt = str(authored_prompt)
        else:
            words = style_prompt if style_prompt else style_words(style_path)
            try:
                prompt = prompt_template.format(name=name, style=words)
            except (KeyError, IndexError, AttributeError, ValueError) as exc:
                raise UsageError(f"--prompt {prompt_template!r} cannot be filled ({type(exc).__name__}: "
                                 f"{exc}); use the fields {{name}} and {{style}}.") from None
        settings[mesh.prim_path] = ObjectSettings(
            style_path=style_path, content_prompt=content_prompt,
            prompts=ObjectPrompts(name=name, prompt=prompt, content_prompt=content_prompt),
            style_source=source)
    return settings


def _style_for(prim, prim_path: str, default_style: Path | None,  # noqa: ANN001
               overrides: list[tuple[str, Path]]) -> tuple[Path, str]:
    attr, value = inherited_attribute(prim, STYLE)
    if attr is not None and value is not None and getattr(value, "path", ""):
        owner = str(attr.GetPrim().GetPath())
        resolved = getattr(value, "resolvedPath", "") or ""
        if not resolved:
            layer = _authoring_layer(attr)
            raise InputError(f"<{owner}> styletex:style @{value.path}@ does not resolve"
                             f"{f' relative to @{layer}@' if layer else ''}; fix the path (it is "
                             "relative to the layer that authors it) or remove the attribute.")
        return Path(resolved), f"schema:{owner}"
    for pattern, image in overrides:
        if fnmatch.fnmatchcase(prim_path, pattern):
            return Path(image), f"override:{pattern}"
    if default_style is not None:
        return Path(default_style), "default"
    raise UsageError(f"<{prim_path}> has no style image: give --style IMAGE, --style 'PATTERN=IMAGE' "
                     "matching it, or author styletex:style on it or an ancestor.")


def _authoring_layer(attr) -> str:  # noqa: ANN001
    for spec in attr.GetPropertyStack():
        if spec.HasDefaultValue():
            return spec.layer.realPath or spec.layer.identifier
    return ""


def _absolute(path: Path | None) -> Path | None:
    if path is None:
        return None
    try:
        return Path(path).expanduser().resolve()
    except OSError:
        return Path(path).absolute()
