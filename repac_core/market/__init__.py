"""The skills marketplace: publish skill packages to a package index, browse, install.

The marketplace is a PEP 503 simple index on disk (``skill-repo/`` by default)
with ``#sha256=`` fragments and PEP 658 metadata files, plus ``catalogue.json``:
every published skill's description as data. Browsing reads only the catalogue;
publishing runs the package's code (in a subprocess) to read its descriptions;
installing verifies every wheel's hash and hands pip only local, verified files.
"""

from __future__ import annotations

from .errors import MarketError

__all__ = ["MarketError"]
