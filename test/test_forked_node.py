"""The supervisor's forked start (uwv_bringup.launch.ForkedNode): a node forked from the
supervisor must not keep the supervisor's signal handlers. The supervisor catches SIGINT,
SIGTERM and SIGHUP to stop the run as on Ctrl-C; a node inherited them before, so a SIGHUP
sent to a forked node set a flag in the node's copy of the supervisor and was otherwise
ignored (a node started as a fresh executable ends on it). Run in a fresh interpreter that
plays the supervisor, so that the fork is not of pytest's process."""

from __future__ import annotations

import signal
import subprocess
import sys
import textwrap

SUPERVISOR = textwrap.dedent('''
    import signal, sys, time
    from pathlib import Path
    from uwv_bringup.launch import STOP_SIGNALS, ForkedNode

    caught = []
    for sig in STOP_SIGNALS:  # as the supervisors do before they start the nodes
        signal.signal(sig, lambda s, _f: caught.append(s))
    sys.path.insert(0, sys.argv[1])
    Path(sys.argv[1], 'sleeper.py').write_text('import time\\ndef main(argv):\\n    time.sleep(30)\\n')
    node = ForkedNode.start('sleeper:main', ['sleeper'], Path(sys.argv[1], 'sleeper.log'), {}, 0)
    time.sleep(0.5)
    node.send_signal(signal.SIGHUP)
    try:
        print(node.wait(timeout=5.0))
    except Exception:
        node.kill()
        print('alive', node.wait(timeout=5.0))
    print(caught)
''')


def test_a_forked_node_ends_on_sighup_as_a_fresh_process_would(tmp_path):
    out = subprocess.run([sys.executable, '-c', SUPERVISOR, str(tmp_path)], capture_output=True, text=True,
                         timeout=60)
    assert out.returncode == 0, out.stderr
    code, caught = out.stdout.split('\n')[:2]
    assert code == str(-signal.SIGHUP), out.stdout  # ended by the signal, not alive 5 s later
    assert caught == '[]', out.stdout  # and the supervisor's own handler did not see it
