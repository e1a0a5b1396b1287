"""``repac market publish``: build skill packages into wheels and add them to the index.

Every package is built (``pip wheel``) and its descriptions read (in a subprocess
that loads the wheel's entry points) before anything is written; then all of them
are added in one atomic step. Any refusal leaves the index as it was.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import tempfile
import tomllib
import zipfile
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path

from packaging.metadata import InvalidMetadata, Metadata
from packaging.requirements import InvalidRequirement, Requirement
from packaging.utils import canonicalize_name
from packaging.version import InvalidVersion

from .catalogue import README_CHARS, Catalogue, Release
from .errors import MarketError, PublishError
from .index import CATALOGUE, SIMPLE, Index, IndexWriter, locked, project_page, root_page, sha256_of
from .names import RESERVED, is_reserved
from .recover import recover
from .text import printable
from .wheelmeta import parse_metadata, read_wheel_metadata

Say = Callable[[str], None]
_IGNORED = shutil.ignore_patterns("build", "dist", "*.egg-info", "__pycache__", ".git", ".nox", ".venv",
                                  ".pytest_cache", ".ruff_cache", "*.pyc")
BUILD_TIMEOUT = 600
DESCRIBE_TIMEOUT = 180


@dataclass
class Built:
    """A package built and inspected, ready to be added."""

    source: Path
    wheel: Path
    metadata: bytes
    release: Release


def build_wheel(source: Path, out: Path, isolation: bool = True) -> Path:
    """Build ``source`` into one wheel in ``out`` with pip (from a clean copy of the tree)."""
    if not source.is_dir():
        raise PublishError(str(source), "not a folder")
    if not (source / "pyproject.toml").exists() and not (source / "setup.py").exists():
        raise PublishError(str(source), "no pyproject.toml (or setup.py): not a Python package")
    tree = out / "src"
    shutil.copytree(source, tree, ignore=_IGNORED)  # stale build/ and egg-info never leak in
    command = [sys.executable, "-m", "pip", "wheel", "--no-deps", "--disable-pip-version-check",
               "-q", "-w", str(out / "wheel"), str(tree)]
    if not isolation:
        command.insert(4, "--no-build-isolation")
    try:
        result = subprocess.run(command, capture_output=True, text=True, timeout=BUILD_TIMEOUT)
    except subprocess.TimeoutExpired as error:
        raise PublishError(str(source), f"the build took longer than {BUILD_TIMEOUT} s") from error
    wheels = sorted((out / "wheel").glob("*.whl"))
    if result.returncode != 0 or len(wheels) != 1:
        tail = "\n    ".join((result.stdout + result.stderr).strip().splitlines()[-15:])
        raise PublishError(str(source), f"the package does not build (pip wheel exited {result.returncode}):"
                                        f"\n    {tail}")
    return wheels[0]


def read_metadata(wheel: Path) -> bytes:
    """The wheel's ``*.dist-info/METADATA``."""
    try:
        return read_wheel_metadata(wheel)
    except MarketError as error:
        raise PublishError(wheel.name, str(error)) from error


def describe_wheel(wheel: Path, work: Path) -> dict:
    """What the wheel's ``repac`` entry points register, read in a subprocess."""
    unpacked = work / "unpacked"
    with zipfile.ZipFile(wheel) as archive:
        archive.extractall(unpacked)
    out = work / "described.json"
    command = [sys.executable, "-m", "repac_core.market._describe", str(unpacked), str(out)]
    try:
        result = subprocess.run(command, capture_output=True, text=True, timeout=DESCRIBE_TIMEOUT,
                                cwd=work)
    except subprocess.TimeoutExpired as error:
        raise PublishError(wheel.name, f"loading its entry points took longer than {DESCRIBE_TIMEOUT} s") from error
    if result.returncode != 0 or not out.exists():
        raise PublishError(wheel.name, f"reading its skills failed:\n{result.stderr.strip()[-2000:]}")
    return json.loads(out.read_text(encoding="utf-8"))


def inspect(source: Path, work: Path, isolation: bool = True, allow_no_skills: bool = False,
            allow_reserved: bool = False) -> Built:
    """Build and describe one package; raises :class:`PublishError` with the reason."""
    wheel = build_wheel(source, work, isolation)
    metadata = read_metadata(wheel)
    try:
        meta = parse_metadata(metadata, wheel.name)
    except MarketError as error:
        raise PublishError(f"{wheel.name} ({source})", str(error)) from error
    label = f"{meta.name} {meta.version} ({source})"
    reserved = is_reserved(meta.name)
    if reserved and not allow_reserved:
        raise PublishError(label, f"{meta.name!r} is a reserved name ({', '.join(sorted(RESERVED))}): a package "
                                  "of that name would replace the core or an installer on every robot; publish it "
                                  "with --allow-reserved only if it is that project")
    found = describe_wheel(wheel, work)
    if found.get("problems"):
        raise PublishError(label, "; ".join(found["problems"]))
    if not found.get("entry_points") and not reserved:
        raise PublishError(label, "it has no entry point in the 'repac' group, so repac would never load it "
                                  "(add [project.entry-points.repac] to its pyproject.toml)")
    provides = found.get("provides", {})
    if not found.get("skills") and not (allow_no_skills and provides) and not reserved:
        what = "; ".join(f"{k}: {', '.join(v)}" for k, v in provides.items())
        hint = f" (it registers {what}: publish it with --allow-no-skills to offer it as a supporting plugin)" \
            if what else ""
        raise PublishError(label, f"the package registers no skills{hint}")
    requires = [str(r) for r in meta.requires_dist]
    data = wheel.read_bytes()
    release = Release.from_dict({
        "name": meta.name, "version": meta.version, "summary": meta.summary, "wheel": wheel.name,
        "sha256": sha256_of(data), "size": len(data), "requires_core": requires_core(requires),
        "requires_python": meta.requires_python, "requires_dist": requires,
        "skills": found.get("skills", []), "provides": provides,
        "published": datetime.now(UTC).isoformat(timespec="seconds"),
        "readme": readme_of(metadata),
    }, label)
    return Built(source, wheel, metadata, release)


def readme_of(metadata: bytes, limit: int = README_CHARS) -> str:
    """The long description (the README) in a wheel's METADATA, as ``repac market show`` prints it.

    Anyone who publishes writes it, so it is made :func:`printable` (no terminal escapes)
    and cut at ``limit`` characters, saying so; "" when the package sets no ``readme``.
    """
    try:
        text = Metadata.from_email(metadata, validate=False).description or ""
    except (InvalidMetadata, ValueError, KeyError):
        return ""  # parse_metadata has already checked the fields publishing needs
    text = printable(text).strip()
    if len(text) > limit:
        text = text[:limit].rstrip() + f"\n[... the README goes on; {len(text) - limit} more characters in the wheel]"
    return text


def requires_core(requires: Sequence[str]) -> str:
    """The specifier of the ``repac`` requirement among ``Requires-Dist`` ("" when none)."""
    for text in requires:
        try:
            requirement = Requirement(text)
        except InvalidRequirement:
            continue
        if canonicalize_name(requirement.name) == "repac" and (
                requirement.marker is None or requirement.marker.evaluate({"extra": ""})):
            return str(requirement.specifier)
    return ""


def declared_release(source: Path) -> tuple[str, str] | None:
    """Name and version from ``pyproject.toml`` when both are static (checked before building)."""
    try:
        project = tomllib.loads((source / "pyproject.toml").read_text(encoding="utf-8")).get("project", {})
    except (OSError, tomllib.TOMLDecodeError):
        return None  # the build will say what is wrong
    if {"name", "version"} & set(project.get("dynamic", ())) or not isinstance(project.get("version"), str):
        return None
    return (project["name"], project["version"]) if isinstance(project.get("name"), str) else None


def _already_published(catalogue: Catalogue, release: Release, label: str, skip_existing: bool, say: Say,
                       step: str) -> bool:
    """True: ``release``'s version is published and ``skip_existing`` skips it (said); published
    without ``skip_existing`` is refused; False: not published yet."""
    if not catalogue.find(release.name, release.version):
        return False
    if skip_existing:
        say(f"{step} {release}: already published, skipped")
        return True
    raise PublishError(label, f"version {release.version} is already published; published versions are "
                              "immutable: raise the version in pyproject.toml")


def _check_skills_new(catalogue: Catalogue, release: Release, label: str) -> None:
    for skill in release.skills:
        owners = {r.project for r in catalogue.skill_releases(skill.name)} - {release.project}
        if owners:
            raise PublishError(label, f"skill {skill.name!r} is already offered by {', '.join(sorted(owners))}; "
                                      "skill names are unique in a marketplace")


def publish(paths: Sequence[str | Path], index: Index, say: Say = print, isolation: bool = True,
            allow_no_skills: bool = False, skip_existing: bool = False,
            allow_reserved: bool = False) -> list[Release]:
    """Publish every package in ``paths`` into the folder index, all or none.

    ``allow_reserved``: also a package of a reserved name (the core, pip, ...; see
    :data:`~repac_core.market.names.RESERVED`), which needs no ``repac`` entry point.
    """
    root = index.path
    if not root.exists():
        say(f"creating a new marketplace index at {root}")
    with tempfile.TemporaryDirectory(prefix="repac-publish-") as tmp, locked(root):
        catalogue = Catalogue.load(index)
        interrupted = recover(root, catalogue, say)
        built: list[Built] = []
        for number, path in enumerate(paths, 1):
            source, step = Path(path).resolve(), f"[{number}/{len(paths)}]"
            declared = declared_release(source)
            try:
                known = catalogue.find(*declared) if declared else None
            except InvalidVersion:
                known = None
            if known and _already_published(catalogue, known, f"{known} ({source})", skip_existing, say, step):
                continue  # known before building: skipped (or refused) without a build
            say(f"{step} building {source} ...")
            item = inspect(source, Path(tmp, str(number)), isolation, allow_no_skills, allow_reserved)
            release = item.release
            label = f"{release} ({source})"
            if _already_published(catalogue, release, label, skip_existing, say, step):
                continue
            _check_skills_new(catalogue, release, label)
            catalogue.add(release)
            built.append(item)
            skills = ", ".join(s.name for s in release.skills) or "no skills"
            say(f"{step} {release}: {skills}")
        if built or interrupted:
            _write(root, catalogue, built, interrupted)
    for item in built:
        say(f"published {item.release} -> {root / item.release.wheel_path}")
    return [b.release for b in built]


def _write(root: Path, catalogue: Catalogue, built: list[Built], rewrite: Iterable[str] = ()) -> None:
    """Stage every new file and the pages of the projects they (or a recovery) touch, then commit."""
    writer = IndexWriter(root)
    try:
        for item in built:
            release = item.release
            writer.stage(release.wheel_path, item.wheel.read_bytes(), new=True)
            writer.stage(release.wheel_path + ".metadata", item.metadata, new=True)
        for project in sorted({b.release.project for b in built} | set(rewrite)):
            if project not in catalogue.projects:  # only an interrupted first publish had it
                (root / SIMPLE / project / "index.html").unlink(missing_ok=True)
                continue
            files = [{"name": r.wheel, "sha256": r.sha256, "requires_python": r.requires_python,
                      "metadata_sha256": sha256_of(_metadata_of(root, r, built))}
                     for r in catalogue.projects[project]]
            writer.stage(f"{SIMPLE}/{project}/index.html", project_page(project, files))
        writer.stage(f"{SIMPLE}/index.html", root_page(catalogue.projects))
        writer.stage(CATALOGUE, catalogue.to_json())  # last: the catalogue names only files in place
    except BaseException:
        writer.discard()
        raise
    writer.commit()


def _metadata_of(root: Path, release: Release, built: list[Built]) -> bytes:
    for item in built:
        if item.release is release:
            return item.metadata
    path = root / (release.wheel_path + ".metadata")
    try:
        return path.read_bytes()
    except OSError as error:
        raise MarketError(f"{path}: missing from the index (restore it, or remove {release} "
                          "from the catalogue)") from error
