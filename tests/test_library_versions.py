"""summary.json's library versions, read from each distribution's ``Version:`` header line (cosim/report/tables.py), are
what importlib.metadata's email parser gives, for every installed distribution."""

from __future__ import annotations

from importlib import metadata

from cosim.report.tables import distribution_version, library_versions


def test_the_header_line_reader_gives_the_parsers_version_for_every_installed_distribution() -> None:
    distributions = list(metadata.distributions())
    assert len(distributions) > 10
    for dist in distributions:
        assert distribution_version(dist) == dist.version, dist.metadata["Name"]  # dist.version: the email parser's


def test_the_summarys_versions_are_the_parsers() -> None:
    versions = library_versions()
    for name in ("numpy", "scipy", "fmpy", "pydantic"):
        assert versions[name] == metadata.version(name)
