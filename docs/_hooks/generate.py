"""MkDocs hook: the reference pages are generated from the code at build time.

A page asks for a generated part with a marker line ``<!-- generated: NAME -->``
(``cli``, ``config``, ``hooks``, ``api``, ``values``, ``planners``, ``states``); the
plugins' pages are their README files, each followed by what the plugin registers.
Nothing here fetches anything: the build works offline.
"""

from __future__ import annotations

import re
import sys
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).parent))

import reference  # noqa: E402
import statediagram  # noqa: E402
from mkdocs.structure.files import File  # noqa: E402

MARKER = re.compile(r"^<!-- generated: (?P<name>[a-z_]+) -->$", re.MULTILINE)
ROOT = Path(__file__).resolve().parents[2]


def on_config(config: Any) -> Any:
    """Each plugin distribution gets a page under Plugins in the navigation."""
    for section in config["nav"]:
        if isinstance(section, dict) and "Plugins" in section:
            section["Plugins"] += [{name: f"plugins/{name}.md"} for name in reference.plugin_names()]
    return config


def on_files(files: Any, config: Any) -> Any:
    """Add the generated files: the state diagram and one page per plugin."""
    files.append(File.generated(config, "reference/states.svg", content=statediagram.svg()))
    for name in reference.plugin_names():
        files.append(File.generated(config, f"plugins/{name}.md", content=reference.plugin_page(name)))
    return files


def on_page_markdown(markdown: str, page: Any, config: Any, files: Any) -> str:
    """Replace each ``<!-- generated: NAME -->`` marker with what ``reference.NAME()`` returns."""
    def replace(match: re.Match[str]) -> str:
        generator = reference.GENERATORS.get(match["name"])
        if generator is None:
            raise ValueError(f"{page.file.src_uri}: no generator {match['name']!r} "
                             f"(known: {', '.join(reference.GENERATORS)})")
        return generator()

    return MARKER.sub(replace, markdown)
