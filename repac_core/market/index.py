"""Where the marketplace lives, reading from it, and writing to it atomically.

An index is a folder (``skill-repo/``) or the URL of a server that serves one.
Its layout::

    catalogue.json                      every published skill's description
    simple/index.html                   PEP 503 project list
    simple/<name>/index.html            links with #sha256= and PEP 658 attributes
    simple/<name>/<wheel>.whl
    simple/<name>/<wheel>.whl.metadata  the wheel's METADATA (PEP 658)

Writes go through :class:`IndexWriter`: every file is written to a temporary file
in its folder and renamed over the old one, under a lock, and a failure part-way
restores what was there, so the index is always the old one or the new one.
"""

from __future__ import annotations

import hashlib
import html
import itertools
import os
import re
import tempfile
import time
import urllib.error
import urllib.parse
import urllib.request
from collections.abc import Generator, Iterable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .errors import IntegrityError, MarketError

DEFAULT_INDEX = "skill-repo"
INDEX_ENV = "REPAC_INDEX"
TIMEOUT_ENV = "REPAC_INDEX_TIMEOUT"
DEFAULT_TIMEOUT = 10.0
TOTAL_TIMEOUT_ENV = "REPAC_DOWNLOAD_TIMEOUT"
DEFAULT_TOTAL_TIMEOUT = 300.0
MAX_PAGE = 8 << 20  # a project page or a wheel's METADATA: far larger than any real one
CATALOGUE = "catalogue.json"
SIMPLE = "simple"
_CHUNK = 1 << 16


def resolve_location(spec: str | None = None) -> str:
    """``spec``, else ``$REPAC_INDEX``, else ``skill-repo/`` under the working directory."""
    return spec or os.environ.get(INDEX_ENV) or DEFAULT_INDEX


def _seconds(variable: str, default: float) -> float:
    try:
        return float(os.environ.get(variable, default))
    except ValueError:
        return default


def default_timeout() -> float:
    return _seconds(TIMEOUT_ENV, DEFAULT_TIMEOUT)


class Index:
    """A marketplace index, on disk or behind an HTTP URL; reads only.

    Every read is bounded: ``timeout`` seconds of silence, ``total_timeout`` seconds
    for a whole file, and a size limit given by the caller (the catalogue's size for
    a wheel), so a hostile or broken server cannot hold or flood an install.
    """

    def __init__(self, location: str | Path | None = None, timeout: float | None = None,
                 total_timeout: float | None = None) -> None:
        text = resolve_location(str(location) if location is not None else None)
        split = urllib.parse.urlsplit(text)
        if split.scheme == "file":  # the folder as pip's --index-url names it (file:///srv/skill-repo)
            text = urllib.request.url2pathname(split.path)
        self.remote = urllib.parse.urlsplit(text).scheme in ("http", "https")
        self.location = text.rstrip("/") + "/" if self.remote else str(Path(text).resolve())
        self.timeout = default_timeout() if timeout is None else timeout
        self.total_timeout = _seconds(TOTAL_TIMEOUT_ENV, DEFAULT_TOTAL_TIMEOUT) if total_timeout is None \
            else total_timeout

    def __str__(self) -> str:
        return self.location

    @property
    def path(self) -> Path:
        if self.remote:
            raise MarketError(f"{self.location} is a server: publishing needs the index folder itself")
        return Path(self.location)

    def url(self, relative: str) -> str:
        """Where ``relative`` is: a URL for a server, a path for a folder."""
        if self.remote:
            return urllib.parse.urljoin(self.location, urllib.parse.quote(relative))
        return str(Path(self.location, relative))

    def check(self) -> None:
        """Raise a clear error when the index folder is missing (servers are checked on use)."""
        if not self.remote and not Path(self.location).is_dir():
            raise MarketError(f"no marketplace index at {self.location}: the folder does not exist "
                              f"(publish there first, or name another with --index or ${INDEX_ENV})")

    def read(self, relative: str, limit: int = MAX_PAGE, what: str = "the file") -> bytes:
        """The bytes of ``relative``, at most ``limit`` of them; errors name the index and the file."""
        return b"".join(self._chunks(relative, limit, what))

    def download(self, relative: str, target: Path, limit: int, what: str = "the wheel") -> str:
        """Copy ``relative`` (at most ``limit`` bytes) to ``target``; returns the sha256 of what was written.

        ``target`` is created only once the source is open and checked.
        """
        digest = hashlib.sha256()
        chunks = self._chunks(relative, limit, what)
        try:
            first = next(chunks, b"")
            with open(target, "wb") as out:
                for chunk in itertools.chain((first,), chunks):
                    digest.update(chunk)
                    out.write(chunk)
        finally:
            chunks.close()
        return digest.hexdigest()

    def _chunks(self, relative: str, limit: int, what: str) -> Generator[bytes, None, None]:
        """The file's bytes as they arrive, stopped at ``limit`` bytes or ``total_timeout`` seconds."""
        deadline = time.monotonic() + self.total_timeout
        done = 0
        with self._open(relative) as (stream, size):
            if size > limit:
                raise IntegrityError(f"{self.url(relative)}: {what} is {size} bytes, more than the {limit} "
                                     "allowed: not read")
            while chunk := self._read_chunk(stream, relative, limit - done + 1):
                done += len(chunk)
                if done > limit:
                    raise IntegrityError(f"{self.url(relative)}: {what} is larger than the {limit} bytes "
                                         f"allowed: stopped after {done} bytes")
                yield chunk
                if time.monotonic() > deadline:
                    raise MarketError(f"{self.url(relative)}: {what} took longer than {self.total_timeout:g} s "
                                      f"to read ({done} bytes so far): stopped (${TOTAL_TIMEOUT_ENV} sets the "
                                      "limit)")

    def _read_chunk(self, stream: Any, relative: str, most: int) -> bytes:
        try:
            reader = getattr(stream, "read1", stream.read)  # what has arrived: a trickle cannot stall a read
            return reader(min(_CHUNK, most))
        except TimeoutError as error:
            raise MarketError(f"{self.url(relative)}: the marketplace stopped answering "
                              f"(no data for {self.timeout:g} s)") from error

    def _local(self, relative: str) -> Path:
        """The index's regular file ``relative``: never outside the folder (no ``..``, no link out)."""
        root = Path(self.location).resolve()
        path = Path(self.location, relative)
        try:
            real = path.resolve(strict=True)
        except FileNotFoundError as error:
            raise MarketError(f"{path}: not in the marketplace index") from error
        except OSError as error:
            raise MarketError(f"{path}: cannot read: {error.strerror or error}") from error
        if root not in real.parents or not real.is_file():
            raise IntegrityError(f"{path}: not a file inside the marketplace index {root}: refused")
        return real

    @contextmanager
    def _open(self, relative: str) -> Iterator[tuple[Any, int]]:
        if not self.remote:
            self.check()
            path = self._local(relative)
            try:
                stream = open(path, "rb")
            except OSError as error:
                raise MarketError(f"{path}: cannot read: {error.strerror or error}") from error
            with stream:
                yield stream, os.fstat(stream.fileno()).st_size
            return
        url = self.url(relative)
        try:
            response = urllib.request.urlopen(url, timeout=self.timeout)  # noqa: S310 - http(s) only
        except urllib.error.HTTPError as error:
            raise MarketError(f"{url}: the marketplace answered {error.code} {error.reason}") from error
        except TimeoutError as error:
            raise MarketError(f"{url}: the marketplace did not answer within {self.timeout:g} s") from error
        except urllib.error.URLError as error:
            reason = error.reason
            if isinstance(reason, TimeoutError):
                raise MarketError(f"{url}: the marketplace did not answer within {self.timeout:g} s") from error
            raise MarketError(f"{url}: cannot reach the marketplace: {reason}") from error
        except OSError as error:
            raise MarketError(f"{url}: cannot reach the marketplace: {error}") from error
        with response:
            try:
                size = int(response.headers.get("Content-Length") or 0)
            except ValueError:
                size = 0
            yield response, size

    def project_files(self, project: str) -> dict[str, IndexedFile]:
        """File name -> hashes from the project's PEP 503 page (the index's word on each file)."""
        text = self.read(f"{SIMPLE}/{project}/index.html", what="the project page").decode("utf-8", "replace")
        found = {}
        for match in _ANCHOR.finditer(text):
            href = _HREF.search(match["attributes"])
            if href is None:
                continue
            meta = _META.search(match["attributes"])
            found[html.unescape(href["file"])] = IndexedFile(href["hash"].lower(),
                                                             meta["hash"].lower() if meta else None)
        return found


@dataclass(frozen=True)
class IndexedFile:
    """One link of a project page: the file's sha256 and its PEP 658 metadata's (None: not offered)."""

    sha256: str
    metadata_sha256: str | None


_ANCHOR = re.compile(r"<a\s(?P<attributes>[^>]*)>")
_HREF = re.compile(r'href="(?P<file>[^"#]+)#sha256=(?P<hash>[0-9a-fA-F]{64})"')
_META = re.compile(r'data-(?:core|dist-info)-metadata="sha256=(?P<hash>[0-9a-fA-F]{64})"')


# -- PEP 503 pages --------------------------------------------------------------------
def _page(title: str, links: Iterable[str]) -> bytes:
    body = "\n".join(links)
    return (f'<!DOCTYPE html>\n<html>\n<head>\n<meta name="pypi:repository-version" content="1.0">\n'
            f"<title>{html.escape(title)}</title>\n</head>\n<body>\n<h1>{html.escape(title)}</h1>\n"
            f"{body}\n</body>\n</html>\n").encode()


def root_page(projects: Iterable[str]) -> bytes:
    """``simple/index.html``: one link per project (normalised names, PEP 503)."""
    return _page("Simple index", (f'<a href="{html.escape(p)}/">{html.escape(p)}</a><br>' for p in sorted(projects)))


def project_page(project: str, files: Iterable[dict[str, str]]) -> bytes:
    """``simple/<project>/index.html``; each file: name, sha256, metadata_sha256, requires_python."""
    links = []
    for f in files:
        attributes = f' data-dist-info-metadata="sha256={f["metadata_sha256"]}"' \
                     f' data-core-metadata="sha256={f["metadata_sha256"]}"'
        if f.get("requires_python"):
            attributes += f' data-requires-python="{html.escape(f["requires_python"])}"'
        name = html.escape(f["name"])
        links.append(f'<a href="{name}#sha256={f["sha256"]}"{attributes}>{name}</a><br>')
    return _page(f"Links for {project}", links)


# -- atomic writes ------------------------------------------------------------------------
class IndexWriter:
    """Stage files, then put them all in place at once (under a lock), or none of them."""

    def __init__(self, root: Path) -> None:
        self.root = root
        self._staged: list[tuple[Path, Path]] = []  # (temporary file, target)

    def stage(self, relative: str, data: bytes, new: bool = False) -> None:
        """Write ``data`` beside its target; ``new=True`` refuses to replace an existing file."""
        target = self.root / relative
        if new and target.exists():
            raise MarketError(f"{target} already exists: published files are never replaced")
        target.parent.mkdir(parents=True, exist_ok=True)
        fd, name = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
        with os.fdopen(fd, "wb") as out:
            out.write(data)
            out.flush()
            os.fsync(out.fileno())
        os.chmod(name, 0o644)
        self._staged.append((Path(name), target))

    def commit(self) -> None:
        """Rename every staged file over its target; on failure restore the old files."""
        done: list[tuple[Path, bytes | None]] = []
        try:
            for temporary, target in self._staged:
                old = target.read_bytes() if target.exists() else None
                os.replace(temporary, target)
                done.append((target, old))
        except BaseException:
            for target, old in reversed(done):
                if old is None:
                    target.unlink(missing_ok=True)
                else:
                    target.write_bytes(old)
            raise
        finally:
            self.discard()

    def discard(self) -> None:
        for temporary, _ in self._staged:
            temporary.unlink(missing_ok=True)
        self._staged.clear()


@contextmanager
def locked(root: Path) -> Iterator[None]:
    """Hold the index's lock file, so two publishers never interleave their writes."""
    root.mkdir(parents=True, exist_ok=True)
    with open(root / ".lock", "a+b") as lock:
        try:
            import fcntl
        except ImportError:  # Windows: no advisory locks; publishing there is single-user
            yield
            return
        fcntl.flock(lock, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(lock, fcntl.LOCK_UN)


def sha256_of(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def check_hash(expected: str, actual: str, what: str) -> None:
    if expected.lower() != actual.lower():
        raise IntegrityError(f"{what}: sha256 mismatch: the index says {expected}, the file is {actual} "
                             "(the file was changed after publishing; it is not installed)")
