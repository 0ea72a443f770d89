"""An SVG's ``<style>`` sheets applied as a browser cascades them.

svgelements reads ``<style>`` rules only for the elements after the sheet in
document order, lets a class rule beat an id rule and knows neither compound
(``.a.b``) nor descendant (``g .a``) selectors. :func:`inline_stylesheets`
resolves the cascade on the XML tree instead: every element's ``style``
attribute becomes the declarations that apply to it in cascade order (sheet
rules by specificity then source order, the element's own ``style``, then
``!important`` rules), so the last declaration of a property wins, which is
how svgelements reads a ``style`` attribute. The sheets are then removed.

Selectors understood: type, ``*``, ``#id``, ``.class`` and their compounds,
joined by descendant (space) or child (``>``) combinators, in comma lists.
Rules with other selectors (attributes, pseudo-classes, ``+``, ``~``) and
at-rules (``@media``, ``@import``) are left out and reported.
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass

_COMMENT = re.compile(r"/\*.*?\*/", re.DOTALL)
_COMPOUND = re.compile(r"^(\*|[A-Za-z_][\w-]*)?((?:[#.][\w-]+)*)$")
_IMPORTANT = re.compile(r"!\s*important\s*$", re.IGNORECASE)


@dataclass(frozen=True)
class _Compound:
    """One compound selector: ``tag`` (None for any), ids and classes all required."""

    tag: str | None
    ids: tuple[str, ...]
    classes: tuple[str, ...]


@dataclass(frozen=True)
class _Rule:
    """A selector (compounds left to right, the combinators between them) and its block."""

    compounds: tuple[_Compound, ...]
    combinators: tuple[str, ...]
    specificity: tuple[int, int, int]
    order: int
    declarations: tuple[tuple[str, str, bool], ...]


def local_name(element: ET.Element) -> str:
    """The tag without its namespace (``{http://www.w3.org/2000/svg}path`` -> ``path``)."""
    return str(element.tag).rsplit("}", 1)[-1]


def parse_declarations(text: str) -> list[tuple[str, str, bool]]:
    """``"a: 1; b: 2 !important"`` -> [(name, value, important), ...], names lowercased."""
    out = []
    for item in text.split(";"):
        name, sep, value = item.partition(":")
        if not sep or not name.strip() or not value.strip():
            continue
        important = _IMPORTANT.search(value) is not None
        value = _IMPORTANT.sub("", value).strip()
        out.append((name.strip().lower(), value, important))
    return out


def _parse_selector(text: str) -> tuple[tuple[_Compound, ...], tuple[str, ...]] | None:
    tokens = text.replace(">", " > ").split()
    compounds: list[_Compound] = []
    combinators: list[str] = []
    pending = " "
    for token in tokens:
        if token == ">":
            if not compounds or pending == ">":
                return None
            pending = ">"
            continue
        match = _COMPOUND.match(token)
        if match is None or not token:
            return None
        tag = match.group(1)
        simple = re.findall(r"[#.][\w-]+", match.group(2))
        if compounds:
            combinators.append(pending)
        compounds.append(_Compound(None if tag in (None, "*") else tag,
                                   tuple(s[1:] for s in simple if s[0] == "#"),
                                   tuple(s[1:] for s in simple if s[0] == ".")))
        pending = " "
    if not compounds or pending == ">":
        return None
    return tuple(compounds), tuple(combinators)


def _split_rules(sheet: str, notes: list[str]) -> list[tuple[str, str]]:
    """(prelude, block) pairs of a sheet, at-rules left out with a note."""
    text = _COMMENT.sub("", sheet)
    pairs = []
    i = 0
    while i < len(text):
        while i < len(text) and text[i].isspace():
            i += 1
        if i >= len(text):
            break
        semicolon, brace = text.find(";", i), text.find("{", i)
        if text[i] == "@":
            notes.append(f"CSS at-rule ignored: {text[i:].split(None, 1)[0].rstrip(';{')}")
            if brace < 0 or 0 <= semicolon < brace:
                i = len(text) if semicolon < 0 else semicolon + 1
                continue
            depth, i = 0, brace
            while i < len(text):
                depth += {"{": 1, "}": -1}.get(text[i], 0)
                i += 1
                if depth == 0:
                    break
            continue
        if brace < 0:
            break
        end = text.find("}", brace)
        end = len(text) if end < 0 else end
        pairs.append((text[i:brace].strip(), text[brace + 1:end]))
        i = end + 1
    return pairs


def parse_stylesheet(sheet: str, notes: list[str], first_order: int = 0) -> list[_Rule]:
    """The rules of one sheet; what cannot be applied is described in ``notes``."""
    rules: list[_Rule] = []
    order = first_order
    for prelude, block in _split_rules(sheet, notes):
        declarations = tuple(parse_declarations(block))
        for selector in prelude.split(","):
            parsed = _parse_selector(selector.strip())
            if parsed is None:
                notes.append(f"CSS selector not supported, rule ignored: {selector.strip()!r}")
                continue
            compounds, combinators = parsed
            specificity = (sum(len(c.ids) for c in compounds),
                           sum(len(c.classes) for c in compounds),
                           sum(c.tag is not None for c in compounds))
            rules.append(_Rule(compounds, combinators, specificity, order, declarations))
            order += 1
    return rules


def _matches_compound(compound: _Compound, element: ET.Element) -> bool:
    if compound.tag is not None and local_name(element) != compound.tag:
        return False
    if compound.ids and any(element.get("id") != i for i in compound.ids):
        return False
    classes = set((element.get("class") or "").split())
    return all(c in classes for c in compound.classes)


def _matches(rule: _Rule, index: int, element: ET.Element,
             parents: dict[ET.Element, ET.Element]) -> bool:
    """Whether compounds[:index + 1] match with compounds[index] on ``element``."""
    if not _matches_compound(rule.compounds[index], element):
        return False
    if index == 0:
        return True
    ancestor = parents.get(element)
    if rule.combinators[index - 1] == ">":
        return ancestor is not None and _matches(rule, index - 1, ancestor, parents)
    while ancestor is not None:
        if _matches(rule, index - 1, ancestor, parents):
            return True
        ancestor = parents.get(ancestor)
    return False


def inline_stylesheets(root: ET.Element) -> list[str]:
    """Fold every ``<style>`` sheet into the ``style`` attributes of ``root``'s tree.

    Changes the tree in place (the ``<style>`` elements are removed) and
    returns notes on the rules that could not be applied.
    """
    notes: list[str] = []
    parents = {child: parent for parent in root.iter() for child in parent}
    sheets = [e for e in root.iter() if isinstance(e.tag, str) and local_name(e) == "style"]
    rules: list[_Rule] = []
    for sheet in sheets:
        rules.extend(parse_stylesheet(sheet.text or "", notes, first_order=len(rules)))
        parent = parents.get(sheet)
        if parent is not None:
            parent.remove(sheet)
    for element in root.iter():
        if not isinstance(element.tag, str):
            continue
        matched = sorted((r for r in rules if _matches(r, len(r.compounds) - 1, element, parents)),
                         key=lambda r: (r.specificity, r.order))
        own = parse_declarations(element.get("style") or "")
        if not matched and not own:
            continue
        ordered = ([(n, v) for r in matched for n, v, imp in r.declarations if not imp]
                   + [(n, v) for n, v, imp in own if not imp]
                   + [(n, v) for r in matched for n, v, imp in r.declarations if imp]
                   + [(n, v) for n, v, imp in own if imp])
        element.set("style", ";".join(f"{n}:{v}" for n, v in ordered))
    return notes
