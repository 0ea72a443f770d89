"""The SVG tree rewritten so svgelements sees only what a browser would draw.

svgelements gets most of SVG right; what it gets wrong is structural, so it is
fixed on the XML tree before svgelements reads it (:func:`prepare_tree`):

- ``<use>`` is expanded here into a ``<g>`` holding a copy of what it
  references (transform, then ``translate(x, y)``, as the spec says); a
  ``<symbol>`` becomes a nested ``<svg>`` sized by the ``<use>`` (default
  100%) with the symbol's ``viewBox`` and ``preserveAspectRatio``
  (svgelements ignores both and draws symbols in place);
- ``<mask>``, ``<marker>`` and ``<symbol>`` are removed: a browser never draws
  their content where it stands (svgelements does, but for ``<defs>``);
- a nested ``<svg>`` without ``viewBox`` is moved by its ``x``/``y`` in a
  wrapping ``<g>`` (svgelements drops them without a viewBox);
- ``<switch>`` keeps its first child whose conditions hold (svgelements draws
  them all);
- an element whose ``opacity`` is 0, and a nested ``<svg>`` of zero width or
  height, get ``display:none`` (at the latter svgelements stops reading the
  file); the outermost ``<svg>`` loses ``x``/``y``, which browsers ignore.

Notes on what is left out (markers, clip paths, masks, CSS rules) are
returned for the caller to log.
"""

from __future__ import annotations

import copy
import xml.etree.ElementTree as ET

import svgelements as se

from drawbot.strokes.svg_css import inline_stylesheets, local_name, parse_declarations

_XLINK_HREF = "{http://www.w3.org/1999/xlink}href"
_MAX_USE_DEPTH = 16
_NOT_RENDERED = ("mask", "marker", "symbol")
_DEFINITIONS = ("defs", "clipPath", "pattern", "linearGradient", "radialGradient", "filter")


def prepare_tree(root: ET.Element) -> list[str]:
    """Rewrite ``root``'s tree in place (see the module doc); return notes."""
    notes = inline_stylesheets(root)
    ids = {e.get("id"): e for e in root.iter() if e.get("id")}
    _expand_uses(root, ids, (), notes)
    _remove_not_rendered(root)
    root.attrib.pop("x", None)  # a browser ignores them on the outermost <svg>
    root.attrib.pop("y", None)
    elements = [e for e in root.iter() if isinstance(e.tag, str)]
    for element in elements:
        if _is_zero(_property(element, "opacity")) or (
                local_name(element) == "svg" and element is not root
                and (_is_zero(element.get("width")) or _is_zero(element.get("height")))):
            # Not drawn; svgelements would stop reading the whole file at a zero-sized <svg>.
            element.set("style", (element.get("style") or "") + ";display:none")
    for element in elements:
        name = local_name(element)
        if name == "switch":
            _keep_first_passing(element)
        elif name == "svg" and element is not root:
            _move_nested_svg(element, notes)
    notes.extend(_unsupported(root))
    return notes


def _property(element: ET.Element, name: str) -> str | None:
    """A property's own value on ``element``: its ``style`` beats the attribute."""
    for key, value, _ in reversed(parse_declarations(element.get("style") or "")):
        if key == name:
            return value
    return element.get(name)


def _is_zero(value: str | None) -> bool:
    """Whether a number, length or percentage is 0 (False when absent or not a number)."""
    if value is None:
        return False
    try:
        return float(value.strip().rstrip("%").removesuffix("px")) == 0.0
    except ValueError:
        return False


def _name(element: ET.Element) -> str:
    """``use 'u1'``, or the bare tag without an id."""
    element_id = element.get("id")
    return f"{local_name(element)} {element_id!r}" if element_id else local_name(element)


def _expand_uses(parent: ET.Element, ids: dict[str | None, ET.Element],
                 chain: tuple[ET.Element, ...], notes: list[str]) -> None:
    """Replace every ``<use>`` under ``parent``; ``chain``: the targets being expanded."""
    for child in list(parent):
        if not isinstance(child.tag, str):
            continue
        if local_name(child) != "use":
            _expand_uses(child, ids, chain, notes)
            continue
        href = child.get("href") or child.get(_XLINK_HREF) or ""
        target = ids.get(href[1:]) if href.startswith("#") else None
        if target is None:
            notes.append(f"{_name(child)}: reference {href!r} not found, skipped")
            parent.remove(child)
            continue
        if target in chain or any(e is child for e in target.iter()):
            notes.append(f"{_name(child)}: circular reference {href!r}, skipped")
            parent.remove(child)
            continue
        if len(chain) >= _MAX_USE_DEPTH:
            notes.append(f"{_name(child)}: references nest deeper than "
                         f"{_MAX_USE_DEPTH}, skipped")
            parent.remove(child)
            continue
        group = _use_group(child, target, notes)
        index = list(parent).index(child)
        parent.remove(child)
        parent.insert(index, group)
        _expand_uses(group, ids, (*chain, target), notes)


def _use_group(use: ET.Element, target: ET.Element, notes: list[str]) -> ET.Element:
    """The ``<g>`` that stands for ``use``: its attributes, a copy of ``target`` inside."""
    skip = {"x", "y", "width", "height", "href", _XLINK_HREF}
    group = ET.Element("{http://www.w3.org/2000/svg}g",
                       {k: v for k, v in use.attrib.items() if k not in skip})
    x, y = _length(use.get("x")), _length(use.get("y"))
    if x is None or y is None:
        notes.append(f"{_name(use)}: relative x/y (%, em) not supported, taken as 0")
        x, y = x or 0.0, y or 0.0
    if x or y:
        group.set("transform", f"{use.get('transform') or ''} translate({x!r},{y!r})".strip())
    if local_name(target) == "symbol":
        keep = {k: v for k, v in target.attrib.items() if k not in ("x", "y", "width", "height")}
        inner = ET.SubElement(group, "{http://www.w3.org/2000/svg}svg", keep)
        inner.set("width", use.get("width") or "100%")
        inner.set("height", use.get("height") or "100%")
        inner.extend(copy.deepcopy(list(target)))
    else:
        group.append(copy.deepcopy(target))
    return group


def _length(text: str | None) -> float | None:
    """An absolute SVG length in user units (CSS px); 0 when absent, None when relative."""
    if not text:
        return 0.0
    value = se.Length(text).value(ppi=96.0)
    return float(value) if isinstance(value, float | int) else None


def _remove_not_rendered(parent: ET.Element) -> None:
    for child in list(parent):
        if isinstance(child.tag, str) and local_name(child) in _NOT_RENDERED:
            parent.remove(child)
        else:
            _remove_not_rendered(child)


def _passes(element: ET.Element) -> bool:
    """Whether a ``<switch>`` child's conditions hold for an English reader with no extensions."""
    if element.get("requiredExtensions") is not None:
        return False
    languages = element.get("systemLanguage")
    if languages is None:
        return True
    return any(lang.strip().lower().split("-")[0] == "en" for lang in languages.split(","))


def _keep_first_passing(switch: ET.Element) -> None:
    kept = False
    for child in list(switch):
        if not isinstance(child.tag, str):
            continue
        if kept or not _passes(child):
            switch.remove(child)
        else:
            kept = True


def _move_nested_svg(svg: ET.Element, notes: list[str]) -> None:
    """Wrap a nested ``<svg>`` without viewBox in ``<g transform="translate(x, y)">``."""
    if svg.get("viewBox") is not None or (svg.get("x") is None and svg.get("y") is None):
        return
    x, y = _length(svg.get("x")), _length(svg.get("y"))
    if x is None or y is None:
        notes.append(f"{_name(svg)}: relative x/y (%, em) without a viewBox not supported, "
                     "ignored")
        return
    svg.attrib.pop("x", None)
    svg.attrib.pop("y", None)
    inner = ET.Element(svg.tag, svg.attrib)
    inner.extend(list(svg))
    tail = svg.tail
    svg.clear()
    svg.tail = tail
    svg.tag = "{http://www.w3.org/2000/svg}g"
    svg.set("transform", f"translate({x!r},{y!r})")
    svg.append(inner)


_LEFT_OUT = (("clip-path", "clip paths not applied"), ("mask", "masks not applied"),
             ("marker-start", "markers not drawn"), ("marker-mid", "markers not drawn"),
             ("marker-end", "markers not drawn"), ("marker", "markers not drawn"))


def _unsupported(root: ET.Element) -> list[str]:
    """Notes on shown elements whose ink the strokes leave out (hidden ones are not noted)."""
    found: dict[str, list[str]] = {}

    def visit(element: ET.Element, visible: bool) -> None:
        if (local_name(element) in _DEFINITIONS
                or (_property(element, "display") or "").strip().lower() == "none"):
            return
        own = (_property(element, "visibility") or "").strip().lower()
        visible = visible if not own or own == "inherit" else own == "visible"
        labels = []
        if local_name(element) == "foreignObject":
            labels.append("foreign objects skipped (no stroke geometry)")
        for prop, what in _LEFT_OUT:
            value = _property(element, prop)
            if value is not None and value.strip().lower() != "none":
                labels.append(what)
        for what in labels if visible else ():
            names = found.setdefault(what, [])
            if _name(element) not in names:
                names.append(_name(element))
        for child in element:
            if isinstance(child.tag, str):
                visit(child, visible)

    visit(root, True)
    return [f"{what}: {', '.join(names)}" for what, names in found.items()]
