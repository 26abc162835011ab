"""matplotlib's text caches, shared by every figure drawn in a block (`shared_text`).

matplotlib caches what it measures and parses of a text per renderer, and each
`savefig` makes a new renderer: every figure of the report measured again the tick
labels and parsed again the mathtext labels that the one before had. Within
`shared_text()`, one cache per kind of renderer (per output type for mathtext) serves
every figure. A text's size and parse depend on the text, its font and the dpi, all in
the caches' keys, and on rcParams, which the caches do not outlive the block to see
change (`mpl.drawing` sets STYLE): the figures are the same, byte for byte. The
caches are matplotlib's own private functions: where they are not as expected (another
matplotlib), they are left alone and the figures are drawn as they would be.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import ExitStack, contextmanager
from functools import lru_cache

import matplotlib.text
from matplotlib.backend_bases import RendererBase
from matplotlib.mathtext import MathTextParser

TEXTS = 8192  # texts measured, per kind of renderer
PARSES = 1024  # mathtext expressions parsed, per output type

_PARSE = getattr(MathTextParser._parse_cached, "__wrapped__", None)
_METRICS = getattr(matplotlib.text, "_get_text_metrics_function", None)
_PARSERS: dict[str, MathTextParser] = {}  # output type -> the parser that parses for all
# kind (the function that measures) -> the renderer's method last asked, its cache
_METHODS: dict[object, Callable[..., tuple[float, float, float]]] = {}
_MEASURES: dict[object, Callable[..., tuple[float, float, float]]] = {}


@lru_cache(PARSES)
def _parse_once(parser: MathTextParser, *key: object) -> object:
    """matplotlib's parse of `key` (expression, dpi, font, antialiasing, glyph flags)."""
    assert _PARSE is not None
    return _PARSE(parser, *key)


def _shared_parse(parser: MathTextParser, *key: object) -> object:
    """The parse of `key` by the first parser of this output type, for every parser."""
    return _parse_once(_PARSERS.setdefault(parser._output_type, parser), *key)


def _shared_metrics(renderer: RendererBase) -> Callable[..., tuple[float, float, float]]:
    """`renderer`'s measure of a text (width, height, descent in pixels), cached for its
    kind: called as (text, font, ismath, dpi), the dpi only a part of the key.

    The kind is the function that measures, not the renderer's class: the SVG and PDF
    renderers are both wrapped in matplotlib's MixedModeRenderer, which hands it on.
    """
    method = renderer.get_text_width_height_descent
    kind = getattr(method, "__func__", method)
    _METHODS[kind] = method
    if kind not in _MEASURES:

        @lru_cache(TEXTS)
        def measure(
            text: str, font: object, ismath: bool | str, dpi: float
        ) -> tuple[float, float, float]:
            return _METHODS[kind](text, font, ismath)

        _MEASURES[kind] = measure
    return _MEASURES[kind]


@contextmanager
def _replaced(owner: object, name: str, value: object) -> Iterator[None]:
    """`owner.name` is `value` within the block."""
    kept = getattr(owner, name)
    setattr(owner, name, value)
    try:
        yield
    finally:
        setattr(owner, name, kept)


@contextmanager
def shared_text() -> Iterator[None]:
    """Within the block, a text is measured once per kind of renderer and a mathtext
    expression parsed once per output type, for every figure drawn; not after it."""
    with ExitStack() as stack:
        if _PARSE is not None:
            stack.enter_context(_replaced(MathTextParser, "_parse_cached", _shared_parse))
        if _METRICS is not None:
            stack.enter_context(
                _replaced(matplotlib.text, "_get_text_metrics_function", _shared_metrics)
            )
        try:
            yield
        finally:  # what rcParams outside the block do to a text's size is not in the keys
            _METHODS.clear()
            _MEASURES.clear()
            _PARSERS.clear()
            _parse_once.cache_clear()
