"""The README a release carries into the catalogue: the wheel's long description, made
printable and capped (``repac market show`` prints it; anyone who publishes writes it)."""

from __future__ import annotations

from repac_core.market.catalogue import README_CHARS, Release
from repac_core.market.publish import readme_of


def metadata(body: str) -> bytes:
    head = "Metadata-Version: 2.4\nName: repac-x\nVersion: 0.1.0\nSummary: x\n"
    return (head + "Description-Content-Type: text/markdown\n\n" + body).encode()


def test_the_readme_is_the_long_description_without_terminal_escapes():
    text = readme_of(metadata("# repac-x\n\nIt \x1b[2Jwaits.\x1b]8;;http://127.0.0.1/\x07here\x1b]8;;\x07\r\n"))
    assert text == "# repac-x\n\nIt waits.here"


def test_a_long_readme_is_cut_saying_so_and_none_is_empty():
    text = readme_of(metadata("a" * (README_CHARS + 500)))
    assert text.startswith("a" * README_CHARS) and text.endswith("[... the README goes on; 500 more characters in "
                                                                 "the wheel]")
    assert readme_of(metadata("")) == ""


def test_the_catalogue_keeps_the_readme_and_reads_an_old_entry_without_one():
    data = {"name": "repac-x", "version": "0.1.0", "wheel": "repac_x-0.1.0-py3-none-any.whl", "sha256": "0" * 64}
    assert Release.from_dict(data, "catalogue").readme == ""
    release = Release.from_dict({**data, "readme": "# repac-x"}, "catalogue")
    assert release.readme == "# repac-x" and release.to_dict()["readme"] == "# repac-x"
