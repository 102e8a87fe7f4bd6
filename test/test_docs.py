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
