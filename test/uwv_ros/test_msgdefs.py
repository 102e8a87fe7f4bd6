"""The bags' message definitions kept in uwv_wire.msgdefs are rosbags' own (the recorder no
longer builds rosbags' Jazzy typestore at its start)."""

from __future__ import annotations

from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from uwv_ros import graph
from uwv_wire import msgdefs


def test_the_table_is_what_the_installed_rosbags_generates():
    assert msgdefs.generate() == msgdefs.MSGDEFS, 'rosbags changed: python -m uwv_wire.msgdefs writes the table again'


def test_every_recorded_type_is_in_the_table():
    recorded = {t for t, _pub, subs in graph.TOPICS.values() if graph.RECORDER in subs} | {graph.PWM_TYPE,
                                                                                      graph.PARAMETER_EVENTS_TYPE}
    assert recorded == set(msgdefs.TYPES) == set(msgdefs.MSGDEFS)


def test_a_bag_from_the_table_is_byte_for_byte_the_bag_from_the_typestore(tmp_path):
    """A channel for every recorded topic and one outside the table (its definition from the
    typestore), a message on it: the two .mcap files are identical."""
    store = get_typestore(Stores.ROS2_JAZZY)
    topics = {topic: msgtype for topic, (msgtype, _pub, subs) in graph.TOPICS.items() if graph.RECORDER in subs}
    topics['/extra'] = 'std_msgs/msg/Float64'
    data = store.serialize_cdr(store.types['std_msgs/msg/Float64'](data=1.5), 'std_msgs/msg/Float64')
    files = []
    for name, args in (('store', lambda _t: {'typestore': store}), ('table', msgdefs.connection_args)):
        (tmp_path / name).mkdir()
        w = Writer(tmp_path / name / 'bag', version=9, storage_plugin=StoragePlugin.MCAP)  # (its name is in it)
        w.open()
        conns = {topic: w.add_connection(topic, msgtype, serialization_format='cdr', **args(msgtype))
                 for topic, msgtype in topics.items()}
        w.write(conns['/extra'], 1_000, data)
        w.close()
        files.append(next((tmp_path / name / 'bag').glob('*.mcap')).read_bytes())
    assert len(files[0]) > 4000 and files[0] == files[1]
