"""domains/ is the human-facing home of the domain files; the packages carry them by link.

The wheels get real copies at build time (test_installed_from_market.py checks the
installed bytes); here the links in the source tree must lead to domains/lego, so
the two can never drift.
"""

from __future__ import annotations

from pathlib import Path

ROOT = Path(__file__).resolve().parents[3]
DOMAIN = ROOT / "domains" / "lego"
APP_DOMAIN = ROOT / "plugins" / "repac-app-lego" / "repac_app_lego" / "domain"
CELL_DATA = ROOT / "plugins" / "repac-cell-mujoco" / "repac_cell_mujoco" / "cell_data"
CELL_FILES = ("cell.yaml", "layout.yaml", "bricks.yaml", "products.yaml")


def test_the_application_package_links_to_domains_lego() -> None:
    assert APP_DOMAIN.is_symlink() and APP_DOMAIN.resolve() == DOMAIN.resolve()


def test_the_cell_package_links_each_of_its_files_to_domains_lego() -> None:
    assert sorted(p.name for p in CELL_DATA.iterdir()) == sorted(CELL_FILES)
    for name in CELL_FILES:
        link = CELL_DATA / name
        assert link.is_symlink() and link.resolve() == (DOMAIN / name).resolve(), name


def test_the_packages_find_their_data_without_a_checkout_search(monkeypatch) -> None:
    from repac_cell_mujoco.data import PACKAGE_DATA
    from repac_cell_mujoco.data import find_data_folder as cell_folder

    from repac_app_lego.data import DOMAIN as found_app
    from repac_app_lego.data import find_data_folder as app_folder

    monkeypatch.delenv("REPAC_LEGO_DATA", raising=False)
    assert app_folder() == found_app and cell_folder() == PACKAGE_DATA
    monkeypatch.setenv("REPAC_LEGO_DATA", "/somewhere/else")
    assert app_folder() == cell_folder() == Path("/somewhere/else")
