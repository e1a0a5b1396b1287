"""The ``repac market ...`` and ``repac skill new`` commands, and ``--fetch-missing``.

``add_commands(commands)`` is called by :func:`repac_core.cli.build_parser` with its
subparsers object. Browsing (``search``, ``show``, ``list``) reads only the catalogue.
Building the parser imports only argparse: each handler imports the catalogue, the index
and ``packaging`` when it runs (``repac --help`` stays fast).
"""

from __future__ import annotations

import argparse
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any

from .text import printable

if TYPE_CHECKING:
    from ..manager import SkillsManager
    from .catalogue import Catalogue, Release
    from .index import Index

#: ``index.DEFAULT_INDEX`` and ``index.INDEX_ENV``, spelt out so that the parser does not import
#: the index's HTTP client (a test checks that they agree).
DEFAULT_INDEX, INDEX_ENV = "skill-repo", "REPAC_INDEX"

Handler = Callable[["SkillsManager", argparse.Namespace], int]


def _print(text: str) -> None:
    """Every line that holds catalogue text goes out through here: no escape reaches the terminal."""
    print(printable(text))


def _index(args: argparse.Namespace) -> Index:
    from .index import Index

    return Index(args.index, args.timeout)


def _catalogue(args: argparse.Namespace) -> Catalogue:
    from .catalogue import Catalogue

    return Catalogue.load(_index(args))


def _dump(data: Any) -> None:
    """``--json``: one JSON document (catalogue text stays as published: JSON escapes control characters)."""
    import json

    print(json.dumps(data, indent=2))


def _index_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--index", metavar="PATH_OR_URL",
                        help=f"the marketplace (default: ${INDEX_ENV}, else ./{DEFAULT_INDEX})")
    parser.add_argument("--timeout", type=float, default=None, metavar="SECONDS",
                        help="how long to wait for a marketplace server (default 10)")


def _compat(release: Release) -> str:
    problem = release.core_problem()
    return "ok" if problem is None else problem


def _installed_note(release: Release) -> str:
    """From the installed distributions' metadata only: browsing imports no plugin."""
    from importlib import metadata

    try:
        version = metadata.version(release.project)
    except metadata.PackageNotFoundError:
        return "no"
    return f"yes ({release.project} {version})"


# -- handlers -------------------------------------------------------------------------------
def _publish(manager: SkillsManager, args: argparse.Namespace) -> int:
    from .index import Index
    from .publish import publish

    index = Index(args.index)
    published = publish(args.paths, index, say=_print, isolation=not args.no_build_isolation,
                        allow_no_skills=args.allow_no_skills, skip_existing=args.skip_existing,
                        allow_reserved=args.allow_reserved)
    print(f"{len(published)} package(s) published to {index}")
    return 0


def _table(raw: Sequence[tuple[str, ...]]) -> str:
    rows = [tuple(printable(c, keep_lines=False) for c in row) for row in raw]
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]) - 1)]
    return "\n".join("  ".join(c.ljust(w) for c, w in zip(r, widths)) + "  " + r[-1] for r in rows)


def _search(manager: SkillsManager, args: argparse.Namespace) -> int:
    catalogue = _catalogue(args)
    hits = catalogue.search(args.text)
    if args.json:
        _dump([{"skill": skill.name if skill else None, "package": release.name, "version": release.version,
                "core": _compat(release), "description": skill.description if skill else release.summary}
               for release, skill in hits])
        return 0 if hits else 1
    if not hits:
        _print(f"no skill or package matches {args.text!r} in {catalogue.source}")
        return 1
    rows = [("SKILL", "PACKAGE", "VERSION", "CORE", "DESCRIPTION")]
    rows += [(skill.name if skill else "-", release.name, release.version, _compat(release),
              skill.description if skill else release.summary) for release, skill in hits]
    print(_table(rows))
    return 0


def _list(manager: SkillsManager, args: argparse.Namespace) -> int:
    catalogue = _catalogue(args)
    rows = [("PACKAGE", "VERSIONS", "CORE", "SKILLS")]
    rows += [(r.name, ", ".join(x.version for x in catalogue.releases(r.name)), _compat(r),
              ", ".join(s.name for s in r.skills) or "-") for r in catalogue.latest()]
    _print(_table(rows) if len(rows) > 1 else f"the marketplace {catalogue.source} is empty")
    return 0


def _release_lines(catalogue: Catalogue, release: Release) -> list[str]:
    from packaging.requirements import Requirement
    from packaging.utils import canonicalize_name

    from ..plugins import core_version

    versions = "; ".join(f"{r.version} ({_compat(r)})" for r in reversed(catalogue.releases(release.name)))
    lines = [f"Package: {release.name} {release.version}: {release.summary}",
             f"Versions: {versions}",
             f"Needs core: repac{release.requires_core or ' (any)'}; installed core {core_version() or '?'}: "
             f"{_compat(release)}"]
    others = [r for r in release.requires_dist if canonicalize_name(Requirement(r).name) != "repac"]
    if others:
        lines.append(f"Depends on: {', '.join(others)}")
    if release.capabilities:
        lines.append(f"Robot capabilities: {', '.join(sorted(release.capabilities))}")
    for kind, names in sorted(release.provides.items()):
        lines.append(f"Also provides {kind.replace('_', ' ')}: {', '.join(names)}")
    lines.append(f"Wheel: {release.wheel} (sha256 {release.sha256})")
    return lines


def _show_json(catalogue: Catalogue, name: str) -> dict[str, Any]:
    """``market show --json``: the release (a package's latest, or the latest offering the skill)."""
    from ..plugins import core_version

    releases = catalogue.releases(name)
    offering = releases or catalogue.skill_releases(name)
    if not offering:
        return {}
    release = offering[-1]
    skill = None if releases else next(s for s in release.skills if s.name == name)
    return {"skill": skill.to_dict() if skill else None, "package": release.to_dict(),
            "versions": [{"version": r.version, "core": _compat(r)} for r in catalogue.releases(release.name)],
            "core": _compat(release), "installed_core": core_version(), "installed": _installed_note(release)}


def _show(manager: SkillsManager, args: argparse.Namespace) -> int:
    from ..showing import format_description
    from .errors import MarketError

    catalogue = _catalogue(args)
    if args.json:
        found = _show_json(catalogue, args.name)
        if not found:
            raise MarketError(f"{args.name!r} is neither a skill nor a package in the marketplace {catalogue.source}")
        _dump(found)
        return 0
    releases = catalogue.releases(args.name)
    if releases:
        release = releases[-1]
        _print("\n".join(_release_lines(catalogue, release)))
        installed = _installed_note(release)
        for skill in release.skills:
            _print(f"\n{format_description(skill)}\nInstalled here: {installed}")
        if release.readme:  # the package's README, as published (printable, capped)
            _print(f"\nREADME of {release.name}:\n\n{release.readme}")
        return 0
    offering = catalogue.skill_releases(args.name)
    if not offering:
        raise MarketError(f"{args.name!r} is neither a skill nor a package in the marketplace {catalogue.source}")
    release = offering[-1]
    skill = next(s for s in release.skills if s.name == args.name)
    _print(format_description(skill))
    _print(f"\nFrom: {release}")
    _print("\n".join(_release_lines(catalogue, release)[1:]))
    _print(f"Installed here: {_installed_note(release)}")
    _print(f"Install: repac market install {release.name}")
    return 0


def _install(manager: SkillsManager, args: argparse.Namespace) -> int:
    from .install import install, robot_capabilities_of

    if args.capabilities is not None:
        capabilities: Any = frozenset(c.strip() for c in args.capabilities.split(",") if c.strip())
    else:
        capabilities, note = robot_capabilities_of(manager, args.config)
        print(note)
    releases = install(args.specs, _index(args), manager, capabilities, say=_print, dry_run=args.dry_run)
    verb = "would install" if args.dry_run else "installed"
    _print(f"{verb}: {', '.join(str(r) for r in releases)}" if releases else
           "nothing to install: what was asked for is installed already")
    return 0


def _serve(manager: SkillsManager, args: argparse.Namespace) -> int:
    from .index import Index
    from .serve import HOST, make_server, url_of

    index = Index(args.index)
    server = make_server(index, args.port, args.host)
    where = "127.0.0.1 only" if args.host == HOST else f"{args.host}: reachable by whoever reaches that address"
    print(f"serving the marketplace {index} at {url_of(server)} ({where}; Ctrl-C stops)", flush=True)
    print(f"  use it with: --index {url_of(server)}   (pip: --index-url {url_of(server)}simple/)", flush=True)
    try:
        server.serve_forever()
    except KeyboardInterrupt:
        pass
    finally:
        server.server_close()
    return 0


def _skill_new(manager: SkillsManager, args: argparse.Namespace) -> int:
    from ..scaffold import create_skill_package

    folder = create_skill_package(args.name, args.path)
    print(f"created {folder}\n  next: pip install -e \"{folder}[test]\" && pytest {folder}"
          f"\n        repac market publish {folder}")
    return 0


# -- --fetch-missing on run and mission -------------------------------------------------------
def _with_fetch(handler: Handler, needed: Callable[[argparse.Namespace], tuple[list[str] | str, bool]]) -> Handler:
    def run(manager: SkillsManager, args: argparse.Namespace) -> int:
        if args.fetch_missing:
            from ..manager import SkillsManager
            from .fetch import fetch_missing
            from .index import Index
            from .install import robot_capabilities_of

            names, only_available = needed(args)
            capabilities, _ = robot_capabilities_of(manager, args.config)  # None: not known before building
            if fetch_missing(manager, names, Index(args.index, args.timeout), robot_capabilities=capabilities,
                             only_available=only_available):
                manager = SkillsManager()
                manager.load()
        return handler(manager, args)

    return run


def _plan_skills(args: argparse.Namespace) -> tuple[list[str] | str, bool]:
    return args.plan, False


def _mission_skills(args: argparse.Namespace) -> tuple[list[str] | str, bool]:
    from ..config import DEFAULT_FILE, default_config_file, load_config
    from ..errors import RepacError
    from .fetch import actions_in_domain, skills_of_actions

    config = load_config(args.config or default_config_file() or DEFAULT_FILE)
    domain = config.components.get("knowledge_base", {}).get("domain")
    planner = config.components.get("planner", {})
    table = planner.get("actions") if isinstance(planner, dict) else None
    try:
        skills = skills_of_actions(actions_in_domain(domain) if isinstance(domain, str) else [], table)
    except RepacError as error:
        raise RepacError(f"{config.source}: components.planner.{error}") from None
    return skills, True


def _add_fetch_missing(commands: Any, name: str, needed: Callable[[argparse.Namespace], Any]) -> None:
    parser = commands.choices.get(name)
    if parser is None or parser.get_default("handler") is None:
        return
    group = parser.add_argument_group("marketplace")
    group.add_argument("--fetch-missing", action="store_true",
                       help="install the skills it needs that are not installed from the marketplace first")
    _index_options(group)
    parser.set_defaults(handler=_with_fetch(parser.get_default("handler"), needed))


def add_commands(commands: Any) -> None:
    """Add ``market`` and ``skill`` to the ``repac`` command, and ``--fetch-missing`` to run/mission."""
    market = commands.add_parser("market", help="publish, browse and install skills (the marketplace)")
    sub = market.add_subparsers(dest="market_command", required=True)

    publish = sub.add_parser("publish", help="build skill packages and add them to the index")
    publish.add_argument("paths", nargs="+", metavar="PATH", help="folders of skill packages (with pyproject.toml)")
    publish.add_argument("--index", metavar="PATH", help=f"the index folder (default: ${INDEX_ENV}, else ./{DEFAULT_INDEX})")
    publish.add_argument("--allow-no-skills", action="store_true",
                         help="also publish plugins that register robots, planners... but no skills")
    publish.add_argument("--skip-existing", action="store_true",
                         help="skip a package whose version is already published (instead of refusing)")
    publish.add_argument("--allow-reserved", action="store_true",
                         help="also publish a package of a reserved name (repac, pip, setuptools, wheel, ...: "
                              "the core's own release), which needs no repac entry point")
    publish.add_argument("--no-build-isolation", action="store_true",
                         help="build with the build tools of this environment (pip wheel --no-build-isolation)")
    publish.set_defaults(handler=_publish)

    search = sub.add_parser("search", help="skills whose name or description holds TEXT (reads the catalogue only)")
    search.add_argument("text")
    search.add_argument("--json", action="store_true", help="the hits as one JSON array")
    _index_options(search)
    search.set_defaults(handler=_search)

    listing = sub.add_parser("list", help="every package in the marketplace")
    _index_options(listing)
    listing.set_defaults(handler=_list)

    show = sub.add_parser("show", help="a skill's or a package's descriptions, versions and compatibility")
    show.add_argument("name", help="a skill or a package")
    show.add_argument("--json", action="store_true", help="the release (and the skill) as JSON")
    _index_options(show)
    show.set_defaults(handler=_show)

    install = sub.add_parser("install", help="check, download, verify and pip-install from the marketplace")
    install.add_argument("specs", nargs="+", metavar="NAME[==VERSION]", help="a package or a skill")
    _index_options(install)
    install.add_argument("--capabilities", metavar="LIST",
                         help="the robot's capabilities, comma-separated (default: the configured robot's, if known)")
    install.add_argument("--config", help="application configuration naming the robot (default: ./repac.toml)")
    install.add_argument("--dry-run", action="store_true", help="check and show what would be installed")
    install.set_defaults(handler=_install)

    serve = sub.add_parser("serve", help="serve the index over HTTP on 127.0.0.1")
    serve.add_argument("--port", type=int, default=8765, help="port (default 8765; 0 picks a free one)")
    serve.add_argument("--host", default="127.0.0.1",
                       help="address to bind (default 127.0.0.1: this machine only; see the marketplace guide's Security, docs/guide/marketplace.md)")
    serve.add_argument("--index", metavar="PATH", help=f"the index folder (default: ${INDEX_ENV}, else ./{DEFAULT_INDEX})")
    serve.set_defaults(handler=_serve)

    skill = commands.add_parser("skill", help="tools for skill authors")
    skill_sub = skill.add_subparsers(dest="skill_command", required=True)
    new = skill_sub.add_parser("new", help="create a skill package that passes its tests and publishes as it is")
    new.add_argument("name", help="the skill's name, an identifier like screw_in")
    new.add_argument("--path", default=".", help="folder to create the package in (default: .)")
    new.set_defaults(handler=_skill_new)

    _add_fetch_missing(commands, "run", _plan_skills)
    _add_fetch_missing(commands, "mission", _mission_skills)

