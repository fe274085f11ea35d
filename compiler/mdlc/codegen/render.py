"""jinja2 environment for compiler/mdlc/templates.

Templates only place text that Python prepared (records of strings, lists);
they compute nothing. Model text reaches a template's output through the
`c_string` and `c_comment` filters only (see cnames), never raw.
"""
from __future__ import annotations

import hashlib
from functools import lru_cache
from pathlib import Path
from typing import Any

import jinja2

from ..build import cache_dir
from .cnames import c_comment, c_string

TEMPLATE_DIR = Path(__file__).resolve().parent.parent / "templates"

# target -> (output file, template) pairs
TARGETS: dict[str, list[tuple[str, str]]] = {
    "c": [("model.c", "c/model.c.j2")],
}


# every mdlc template environment: C, FMI XML and HTML
OPTIONS: dict[str, Any] = dict(undefined=jinja2.StrictUndefined, trim_blocks=True,
                               lstrip_blocks=True, keep_trailing_newline=True,
                               autoescape=False)


def template_environment(folder: Path) -> jinja2.Environment:
    """A jinja2 environment for the templates in `folder`. Compiling the
    templates took ~0.1 s of every build, so their code is kept in
    $MDLC_CACHE/templates (jinja2 checks each entry against the template's
    text; the folder's name covers jinja2's version and the options, which
    shape the compiled code but not jinja2's key)."""
    fingerprint = hashlib.sha256(f"{jinja2.__version__} {sorted(OPTIONS.items())!r} "
                                 f"{folder}".encode()).hexdigest()[:16]
    cache = cache_dir() / "templates" / fingerprint
    cache.mkdir(parents=True, exist_ok=True)
    return jinja2.Environment(loader=jinja2.FileSystemLoader(str(folder)),
                              bytecode_cache=jinja2.FileSystemBytecodeCache(str(cache)),
                              **OPTIONS)


@lru_cache(maxsize=1)
def environment() -> jinja2.Environment:
    env = template_environment(TEMPLATE_DIR)
    env.filters["c_string"] = c_string
    env.filters["c_comment"] = c_comment
    return env


def render(template: str, context: dict[str, Any]) -> str:
    return environment().get_template(template).render(**context)
