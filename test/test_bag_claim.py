"""The bag folder a run claims before anything starts (uwv_bringup.launch.claim_bag): a name
in use by a run still starting, or taken, is never shared."""

from __future__ import annotations

import os

import pytest

from uwv_bringup.launch import UsageError, claim_bag


def test_the_default_name_in_use_or_taken_gets_the_next_suffix(tmp_path):
    base = tmp_path / 'nominal_abs_20261216T053318Z'
    first, lock1 = claim_bag(base, named=False)
    assert first == base and (tmp_path / f'{base.name}.logs' / 'run.lock').read_text() == f'{os.getpid()}\n'
    second, lock2 = claim_bag(base, named=False)  # the first still starting: its logs are locked
    assert second == tmp_path / f'{base.name}_2'
    (tmp_path / f'{base.name}_3').mkdir()  # a bag of that name exists, from an earlier run
    third, lock3 = claim_bag(base, named=False)
    assert third == tmp_path / f'{base.name}_4'
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(
        [f'{base.name}.logs', f'{base.name}_2.logs', f'{base.name}_3', f'{base.name}_4.logs'])
    for fh in (lock1, lock2, lock3):
        fh.close()


def test_a_named_bag_in_use_or_taken_is_an_error_and_free_logs_are_reused(tmp_path):
    bag = tmp_path / 'run'
    _claimed, lock = claim_bag(bag, named=True)
    with pytest.raises(UsageError, match=rf'--bag: {bag} is in use by another run \(supervisor pid {os.getpid()}\)'):
        claim_bag(bag, named=True)
    lock.close()
    # the run that held it ended before writing a bag (a bad start): its logs folder is reused
    again, lock = claim_bag(bag, named=True)
    assert again == bag
    lock.close()
    bag.mkdir()
    with pytest.raises(UsageError, match='exists already'):
        claim_bag(bag, named=True)


def test_run_paper_default_out_takes_the_next_suffix(tmp_path):
    from uwv_bringup.paper import claim_default_out

    base = tmp_path / 'bags' / 'paper_20261216T053514Z'
    assert claim_default_out(base) == base and base.is_dir()
    assert claim_default_out(base) == base.with_name(f'{base.name}_2')
    assert claim_default_out(base) == base.with_name(f'{base.name}_3')
