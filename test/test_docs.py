"""Generated documentation stays true to the code."""

from __future__ import annotations

from test.conftest import ROOT


def test_the_parameter_reference_is_current():
    """docs/parameters.md is what ``python -m uwv_bringup.params_doc`` prints now: a parameter
    added, removed or re-described in the schema, or a shipped value changed, must regenerate it."""
    from uwv_bringup.params_doc import markdown

    current = (ROOT / 'docs' / 'parameters.md').read_text()
    assert current == markdown(), 'docs/parameters.md is stale: python -m uwv_bringup.params_doc > docs/parameters.md'
    for key in ('vehicle.mass', 'events.thruster.efficiency', 'observer.abs.Lambda', 'controller.anlpd.b_p',
                'realism.net_buoyancy_offset', 'sensors.depth.noise_std'):
        assert f'| `{key}` |' in current


def test_the_citation_file_and_the_license_agree_with_the_package():
    """CITATION.cff is valid YAML with the fields a citation needs, and its version and licence
    are the package's (pyproject.toml, and the metadata of the installed package, so the build
    backend read them), whose licence text is LICENSE."""
    import tomllib
    from importlib import metadata

    import yaml

    project = tomllib.loads((ROOT / 'pyproject.toml').read_text())['project']
    cff = yaml.safe_load((ROOT / 'CITATION.cff').read_text())
    assert cff['cff-version'] == '1.2.0' and cff['type'] == 'software'
    assert str(cff['version']) == project['version']
    assert cff['license'] == project['license'] == 'Apache-2.0'
    installed = metadata.metadata('uwv')
    assert installed['Version'] == project['version'] and installed['License-Expression'] == 'Apache-2.0'
    assert 'LICENSE' in installed.get_all('License-File')
    paper = cff['preferred-citation']
    assert paper['journal'] == 'Ocean Engineering' and paper['year'] == 2020 and paper['start'] == 107080
    assert [a['family-names'] for a in paper['authors']] == ['Guerrero', 'Torres', 'Creuze', 'Chemori']
    text = (ROOT / 'LICENSE').read_text()
    assert 'Apache License' in text and 'Version 2.0, January 2004' in text and 'END OF TERMS AND CONDITIONS' in text
