"""The file side of ``armbt import``: a bounded look at the XML before it is translated, file names for its
SubTrees, and the writing of the tree files (only the ones named, only in the output's folder).

The translation itself (XML elements to tree nodes) is :mod:`armbt.bt.btcpp.xml_import`; this module is what stands
between it and a shared file: the XML is scanned incrementally (expat, no recursion) and refused at the first
element past a limit, a DTD is refused (a BT.CPP file has none, and entities are how XML bombs are built),
and every SubTree ID becomes a plain file name in the output's folder, so ``ID="../../x"`` writes
``x.yaml`` beside the output and never anywhere else.
"""

from __future__ import annotations

import os

from ..errors import ArmbtError
from ..files import FileRefused, check_replaceable, safe_file_name, write_new

MAX_DEPTH = 64  #: nested elements (the YAML loader's depth: an imported tree must load again)
MAX_ELEMENTS = 100_000  #: elements in one file (far above a Groot2 tree; 1 M siblings took a minute)
MAX_ATTRIBUTE = 1024 * 1024  #: characters in one attribute value (the YAML loader's scalar limit)


class XmlRefused(ArmbtError):
    """XML that is bigger, deeper or stranger than a BT.CPP tree file."""


def check_xml(text: str, source: str = "<xml>") -> None:
    """Refuse (one line) XML nested deeper than :data:`MAX_DEPTH`, with more than :data:`MAX_ELEMENTS`
    elements, an attribute over :data:`MAX_ATTRIBUTE` characters, or any DTD; otherwise return (a syntax error
    is left to the parser that follows, which reports it)."""
    if "<!DOCTYPE" in text or "<!ENTITY" in text:
        raise XmlRefused(f"{source}: a DTD (<!DOCTYPE>) is not read: BehaviorTree.CPP files have none")
    from xml.parsers import expat

    parser = expat.ParserCreate()  # counting only: no element objects are built (a million siblings stay cheap)
    depth = [0]
    elements = [0]

    def start(tag, attributes):
        depth[0] += 1
        elements[0] += 1
        if depth[0] > MAX_DEPTH:
            raise XmlRefused(f"{source}: elements nested more than {MAX_DEPTH} deep (depth limit)")
        if elements[0] > MAX_ELEMENTS:
            raise XmlRefused(f"{source}: more than {MAX_ELEMENTS} elements (element limit)")
        for name, value in attributes.items():
            if len(value) > MAX_ATTRIBUTE:
                raise XmlRefused(f"{source}: <{tag}> attribute '{name[:40]}' has {len(value)} "
                                 f"characters, more than {MAX_ATTRIBUTE} (attribute limit)")

    def end(tag):
        depth[0] -= 1

    parser.StartElementHandler, parser.EndElementHandler = start, end
    try:
        parser.Parse(text, True)
    except expat.ExpatError:
        return  # the translation's own parse reports it, with its line and column


def subtree_file(tree_id: str, taken: dict[str, str]) -> str:
    """The file a SubTree ``tree_id`` is written to: a plain name (:func:`~armbt.files.safe_file_name`) that no
    other ID of the same import has (``taken``: ID -> file, updated)."""
    if tree_id in taken:
        return taken[tree_id]
    stem = safe_file_name(tree_id)
    name, n = f"{stem}.yaml", 2
    while name in taken.values():
        name, n = f"{stem}_{n}.yaml", n + 1
    taken[tree_id] = name
    return name


def write_import(output: str, text: str, subtrees: dict[str, str], *, force: bool = False) -> list[str]:
    """Write the imported tree to ``output`` and each SubTree file (name -> text, plain names) beside it.
    Nothing is written unless every file can be: an existing one needs ``force``, a symlink or a non-file
    is never replaced. Returns the paths written, the output first."""
    folder = os.path.dirname(os.path.abspath(output))
    if not os.path.isdir(folder):
        raise FileRefused(f"{output}: its folder {folder} does not exist")
    files = {os.path.basename(output): text, **subtrees}
    if len(files) < 1 + len(subtrees):
        raise FileRefused(f"{output}: a SubTree's file has the output's name; choose another -o")
    for name in files:  # every file checked before the first is written
        check_replaceable(os.path.join(folder, name), force)
    return [write_new(folder, name, body, replace=force) for name, body in files.items()]
