"""YAML as the project's hand-written files (missions, configurations) use it: PyYAML's safe loader with
anchors and aliases refused, and every failure a yaml.YAMLError.

Those files have no use for aliases, and an alias is how a few hundred bytes become gigabytes (a "billion
laughs": each alias of a list of aliases multiplies the document): refused as the document is composed, a
file's values can be no larger than the file. Input Python itself cannot build (an integer of more digits
than int() converts, nesting deeper than the recursion limit) is a YAMLError too, as is [ or { nested more than
MAX_FLOW_DEPTH deep (refused as it is read, before PyYAML's scanner slows with every level), so a caller's one except
clause covers all bad input; the errors carry PyYAML's problem and problem_mark (the line) where known.
"""

from __future__ import annotations

import math
import sys
from typing import Any

import yaml
from yaml.composer import ComposerError
from yaml.constructor import ConstructorError
from yaml.scanner import ScannerError

_TOO_DEEP = "nested too deeply"
MAX_FLOW_DEPTH = 100  # [ or { a document may nest: the project's files have a few, and PyYAML's scanner keeps a
                      # possible key for every level open and checks them all at every token, so 5,000 '[' took ~1 s


class NoAliasLoader(yaml.SafeLoader):
    """SafeLoader that stops at the first anchor (&name) or alias (*name), and at a flow collection ([ or {)
    nested more than MAX_FLOW_DEPTH deep."""

    def compose_node(self, parent: yaml.Node | None, index: object) -> yaml.Node:
        event = self.peek_event()
        if isinstance(event, yaml.AliasEvent) or getattr(event, "anchor", None) is not None:
            raise ComposerError(None, None, "anchors and aliases (&name, *name) are not allowed here",
                                event.start_mark)
        return super().compose_node(parent, index)

    def fetch_flow_collection_start(self, token_class: type) -> None:
        """A [ or { opening; a ScannerError where it would open level MAX_FLOW_DEPTH + 1."""
        if self.flow_level >= MAX_FLOW_DEPTH:
            raise ScannerError(None, None, f"{_TOO_DEEP} (more than {MAX_FLOW_DEPTH} levels of [ or {{)",
                               self.get_mark())
        super().fetch_flow_collection_start(token_class)

    def construct_yaml_int(self, node: yaml.ScalarNode) -> int:
        """An integer; a ConstructorError where Python refuses to convert it (more than 4300 digits)."""
        try:
            return super().construct_yaml_int(node)
        except ValueError:  # the resolver matched the syntax: only the digit limit is left to fail
            raise ConstructorError(None, None, f"an integer of more than {sys.get_int_max_str_digits()} digits",
                                   node.start_mark) from None


NoAliasLoader.add_constructor("tag:yaml.org,2002:int", NoAliasLoader.construct_yaml_int)


def compose(text: str) -> yaml.Node | None:
    """The node tree of a one-document text (None when empty); yaml.YAMLError, with a one-line problem, when
    it is not valid YAML, has an anchor or alias, or nests too deeply."""
    try:
        loader = NoAliasLoader(text)  # its reader refuses control characters here, as a ReaderError
    except yaml.reader.ReaderError as exc:  # the one error with no problem line: made one, with its line
        raise yaml.MarkedYAMLError(problem=f"character #x{exc.character:04x} is not allowed in YAML",
                                   problem_mark=_mark(text, exc.position)) from None
    try:
        return loader.get_single_node()
    except RecursionError:
        raise yaml.MarkedYAMLError(problem=_TOO_DEEP) from None
    finally:
        loader.dispose()


def _mark(text: str, index: int) -> yaml.Mark:
    """The place of text[index], as PyYAML's errors carry it."""
    line_start = text.rfind("\n", 0, index) + 1
    return yaml.Mark("<unicode string>", index, text.count("\n", 0, index), index - line_start, None, None)


def construct(node: yaml.Node) -> Any:
    """The Python value of a composed node (deeply); yaml.YAMLError when a value cannot be built."""
    loader = NoAliasLoader("")
    try:
        return loader.construct_object(node, deep=True)
    except RecursionError:
        raise yaml.MarkedYAMLError(problem=_TOO_DEEP, problem_mark=node.start_mark) from None
    finally:
        loader.dispose()


def load(text: str) -> Any:
    """The value of a one-document text (None when empty), as yaml.safe_load without aliases."""
    node = compose(text)
    return None if node is None else construct(node)


def finite(value: Any) -> float | None:
    """A number of a parsed document, YAML's or JSON's (an int of any number of digits, or a float), as a
    finite float; None for anything else, an integer beyond a float's range among them."""
    if not isinstance(value, (int, float)) or isinstance(value, bool):
        return None
    try:
        number = float(value)
    except OverflowError:
        return None
    return number if math.isfinite(number) else None
