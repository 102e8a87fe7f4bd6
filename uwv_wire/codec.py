"""The message codec the nodes use: ``uwv_wire.cdr`` (default) or, with ``UWV_WIRE=rosbags``,
``uwv_wire.typestore`` (rosbags' generic serialisation). Same API, same bytes."""

from __future__ import annotations

import os

if os.environ.get('UWV_WIRE', 'cdr') == 'rosbags':
    from . import typestore as wire
else:
    from . import cdr as wire

__all__ = ['wire']
