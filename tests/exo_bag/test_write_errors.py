"""exo_bag write errors (issue 10): a full disk injected into the writer's file, in-process.

:class:`DiskFull` stands in for the writer's unbuffered file: it accepts bytes up to a capacity
(a short write first, then ``ENOSPC``, as a full file system does) and gives the space back on
``truncate``; ``stuck`` keeps refusing after the first failure (no room even for the summary).
The recorder parts run on a node of their own domain, with messages handed to its callbacks
(no DDS traffic); the process-level runs are in tests/faults/test_bag_faults.py.
"""

import errno
import os
import re

import pytest

from exo_bag import BagError, BagWriter, check_output, open_bag, recover
from exo_bag.errors import BagWriteError, describe_os_error

rclpy = pytest.importorskip('rclpy')
from rclpy.serialization import serialize_message  # noqa: E402
from std_msgs.msg import String  # noqa: E402

ENOSPC_TEXT = 'No space left on device (ENOSPC)'
#: Chunk size of the recorder tests (bytes, uncompressed).
CHUNK = 20_000


class DiskFull:
    """A file object with room for ``capacity`` bytes in all (see the module docstring)."""

    def __init__(self, fh, capacity, *, stuck=False, max_chunk=None, refuse=None):
        self.fh = fh
        self.capacity = capacity
        self.stuck = stuck
        self.max_chunk = max_chunk
        self.refuse = refuse  # bytes: a write containing them fails (too big to fit)
        self.failed = False

    def write(self, data):
        room = self.capacity - self.fh.tell()
        if (room <= 0 or (self.stuck and self.failed)
                or (self.refuse is not None and self.refuse in bytes(data))):
            self.failed = True
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        n = min(len(data), room, self.max_chunk or len(data))
        return self.fh.write(bytes(data[:n]))

    def __getattr__(self, name):
        return getattr(self.fh, name)


def _msg(i):
    return String(data=f'message {i:06d} ' + 'x' * 200)


def _fill(writer, limit=100_000):
    """Write messages until the writer raises; (index of the failing message, the error)."""
    for i in range(limit):
        try:
            writer.write_message('/a', _msg(i), 1_000_000 * (i + 1))
        except BagWriteError as err:
            return i, err
    raise AssertionError('the disk never filled')


def _texts(path):
    from rclpy.serialization import deserialize_message
    with open_bag(path) as reader:
        return [deserialize_message(m.data, String).data for m in reader.messages()]


# -------------------------------------------------------------------------------------------
# the writer
# -------------------------------------------------------------------------------------------

def test_describe_os_error():
    assert describe_os_error(OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))) == ENOSPC_TEXT
    assert describe_os_error(OSError('odd')) == 'odd'


def test_disk_full_keeps_every_complete_chunk_and_closes_the_bag(tmp_path):
    out = tmp_path / 'full'
    writer = BagWriter(out, chunk_size=4096, compression='none')
    writer._fh = DiskFull(writer._fh, 60_000)
    failed_at, err = _fill(writer)
    assert str(err) == f'{out / "full_0.mcap"}: write failed: {ENOSPC_TEXT}'
    assert err.errno == errno.ENOSPC and writer.error is err
    kept = writer.message_counts['/a']
    assert 0 < kept < failed_at  # the failed chunk is gone, the ones before it are complete
    with pytest.raises(BagWriteError):  # nothing more is accepted
        writer.write_message('/a', _msg(0), 1)
        writer.flush()
    writer.close()  # already reported: no second raise
    writer.close()
    assert writer.summary_written
    assert sorted(os.listdir(out)) == ['full_0.mcap', 'metadata.yaml']
    assert _texts(out) == [_msg(i).data for i in range(kept)]
    with open_bag(out) as reader:
        assert reader.message_count == kept and reader.topics['/a'].count == kept
    assert os.path.getsize(out / 'full_0.mcap') <= 60_000


def test_no_room_for_the_summary_leaves_a_recoverable_file(tmp_path):
    out = tmp_path / 'stuck'
    writer = BagWriter(out, chunk_size=4096, compression='zstd')
    writer._fh = DiskFull(writer._fh, 30_000, stuck=True)
    _, err = _fill(writer)
    kept = writer.message_counts['/a']
    writer.close()
    assert not writer.summary_written and kept > 0
    assert os.listdir(out) == ['stuck_0.mcap']
    with pytest.raises(BagError, match='truncated'):
        open_bag(out)
    stats = recover(out, tmp_path / 'fixed')
    assert stats.messages == kept
    assert _texts(tmp_path / 'fixed') == [_msg(i).data for i in range(kept)]


def test_short_writes_are_completed(tmp_path):
    writer = BagWriter(tmp_path / 'short.mcap', chunk_size=1000)
    writer._fh = DiskFull(writer._fh, 10 ** 9, max_chunk=7)  # at most 7 bytes per write call
    for i in range(50):
        writer.write_message('/a', _msg(i), i + 1)
    writer.close()
    assert _texts(tmp_path / 'short.mcap') == [_msg(i).data for i in range(50)]


def test_error_first_met_in_close_is_raised_by_close(tmp_path):
    out = tmp_path / 'late.mcap'
    writer = BagWriter(out, chunk_size=10 ** 6, compression='none')
    for i in range(20):  # about 4.6 kB, all in the open chunk
        writer.write_message('/a', _msg(i), i + 1)
    size = writer._pos
    writer._fh = DiskFull(writer._fh, size + 3000)  # the chunk does not fit, the summary does
    with pytest.raises(BagWriteError, match='No space left'):
        writer.close()
    writer.close()
    assert writer.summary_written  # the rewind freed room for the (empty) summary
    with open_bag(out) as reader:
        assert reader.message_count == 0 and '/a' in reader.topics


def test_smallest_tail_when_the_metadata_record_does_not_fit(tmp_path):
    out = tmp_path / 'tail'
    writer = BagWriter(out, chunk_size=2000)
    writer.set_custom_data('scenario', 'rehab')
    for i in range(30):
        writer.write_message('/a', _msg(i), i + 1)
    writer._fh = DiskFull(writer._fh, 10 ** 9, refuse=b'serialized_metadata')
    with pytest.raises(BagWriteError):
        writer.close()
    assert writer.summary_written
    with open_bag(out) as reader:  # summary without the rosbag2 record; metadata.yaml kept it
        assert reader.message_count == 30 and reader.custom_data == {'scenario': 'rehab'}
    assert _texts(out) == [_msg(i).data for i in range(30)]


def test_header_write_error_leaves_no_file(tmp_path, monkeypatch):
    import exo_bag.writer as writer_module
    real_open = open

    def full_open(path, mode='r', *args, **kwargs):
        return DiskFull(real_open(path, mode, *args, **kwargs), 0)
    monkeypatch.setattr(writer_module, 'open', full_open, raising=False)
    with pytest.raises(BagWriteError, match='No space left'):
        BagWriter(tmp_path / 'none')
    assert os.listdir(tmp_path / 'none') == []


def test_check_output_names_path_and_reason(tmp_path, monkeypatch):
    (tmp_path / 'file').write_text('x')
    with pytest.raises(BagError, match=re.escape(f'{tmp_path}/file/sub/bag: cannot create '
                                                 f'folder ({tmp_path}/file is not a folder)')):
        check_output(tmp_path / 'file' / 'sub' / 'bag')
    with pytest.raises(BagError, match='exists and is not a folder'):
        check_output(tmp_path / 'file')
    (tmp_path / 'locked').mkdir()
    real_access = os.access
    monkeypatch.setattr(os, 'access', lambda p, m: (os.fspath(p) != str(tmp_path / 'locked')
                                                     and real_access(p, m)))
    with pytest.raises(BagError, match=re.escape(f'cannot create folder in {tmp_path}/locked '
                                                 '(permission denied)')):
        check_output(tmp_path / 'locked' / 'bag')
    with pytest.raises(BagError, match='cannot write in'):
        check_output(tmp_path / 'locked')
    check_output(tmp_path / 'new' / 'deeper' / 'bag')  # creatable: no error


# -------------------------------------------------------------------------------------------
# the recorder's handling (in-process node, callbacks fed directly)
# -------------------------------------------------------------------------------------------

@pytest.fixture
def rclpy_context(ros_domain_id):
    rclpy.init()
    yield
    rclpy.try_shutdown()


def _recorder(tmp_path, mode, capacity=None, **kwargs):
    from rclpy.parameter import Parameter
    from exo_bag.recorder import LossCounter, Recorder
    node = Recorder(parameter_overrides=[
        Parameter('output', Parameter.Type.STRING, str(tmp_path / 'rec')),
        Parameter('topics', Parameter.Type.STRING_ARRAY, ['/t']),
        Parameter('compression', Parameter.Type.STRING, 'none'),
        Parameter('flush_period', Parameter.Type.DOUBLE, 0.0),
        Parameter('on_record_error', Parameter.Type.STRING, mode)])
    node._writer._fh = DiskFull(node._writer._fh, capacity or 10 ** 9, **kwargs)
    node._writer._chunk_size = CHUNK
    node._writer.add_topic('/t', 'std_msgs/msg/String')
    callback = node._make_callback('/t', LossCounter(), [])
    return node, callback.take


def _fill_up(node, take, chunks=3):
    """Feed until ``chunks`` chunks are written, then leave room for half a chunk."""
    i = 0
    while node._writer._chunk_count < chunks:
        _feed(take, 1, start=i)
        i += 1
    node._writer._fh.capacity = node._writer._pos + CHUNK // 2
    return i


def _feed(take, n, start=0):
    for i in range(start, start + n):
        data = serialize_message(_msg(i))
        take(data, {'received_timestamp': 10 ** 9 + i, 'source_timestamp': 10 ** 9 + i,
                    'publication_sequence_number': i + 1})


def _error_lines(text):
    return [line for line in text.splitlines() if 'Recording failed' in line]


def test_recorder_stop_mode_one_line_closed_bag_exit_1(tmp_path, rclpy_context, capfd):
    node, take = _recorder(tmp_path, 'stop')
    fed = _fill_up(node, take)
    _feed(take, 400, start=fed)
    assert node.write_error and node.stop_requested and node.exit_code == 1
    kept = node.message_counts['/t']
    node.close()
    node.destroy_node()
    err = capfd.readouterr().err
    (line,) = _error_lines(err)
    assert str(tmp_path / 'rec' / 'rec_0.mcap') in line and ENOSPC_TEXT in line
    assert f'closed the bag with the {kept} messages' in line and 'exiting with code 1' in line
    assert 'Traceback' not in err
    assert _texts(tmp_path / 'rec') == [_msg(i).data for i in range(kept)]


def test_recorder_continue_mode_keeps_running_and_warns_throttled(tmp_path, rclpy_context,
                                                                  capfd):
    node, take = _recorder(tmp_path, 'continue')
    fed = _fill_up(node, take)
    _feed(take, 400, start=fed)
    assert node.write_error and not node.stop_requested
    _feed(take, 500, start=fed + 400)  # still arriving: dropped, one throttled warning
    assert node.dropped > 500 and node.exit_code == 1
    node.close()
    node.destroy_node()
    err = capfd.readouterr().err
    (line,) = _error_lines(err)
    assert 'on_record_error=continue: no longer recording' in line
    assert len([x for x in err.splitlines() if 'Not recording since the write error' in x]) == 1
    assert f'{node.dropped} messages received after the write error' in err
    assert 'Traceback' not in err


def test_recorder_no_room_for_summary_points_to_recover(tmp_path, rclpy_context, capfd):
    node, take = _recorder(tmp_path, 'stop', stuck=True)
    fed = _fill_up(node, take)
    _feed(take, 400, start=fed)
    kept = node.message_counts['/t']
    node.close()
    node.destroy_node()
    (line,) = _error_lines(capfd.readouterr().err)
    assert f'no room to close the bag: `ros2 bag recover {tmp_path / "rec"}`' in line
    assert recover(tmp_path / 'rec', tmp_path / 'fixed').messages == kept


def test_recorder_error_in_close_exits_1(tmp_path, rclpy_context, capfd):
    node, take = _recorder(tmp_path, 'stop')
    node._writer._chunk_size = 10 ** 7
    _feed(take, 50)
    node._writer._fh.capacity = node._writer._pos + 10  # the last chunk will not fit
    assert node.write_error is None
    node.close()
    node.destroy_node()
    assert node.write_error and node.exit_code == 1
    (line,) = _error_lines(capfd.readouterr().err)
    assert ENOSPC_TEXT in line


def test_on_record_error_is_checked(tmp_path, rclpy_context):
    from rclpy.parameter import Parameter
    from exo_bag.recorder import Recorder
    with pytest.raises(ValueError, match="on_record_error: 'later' is not one of stop, "
                                         "continue"):
        Recorder(parameter_overrides=[
            Parameter('output', Parameter.Type.STRING, str(tmp_path / 'x')),
            Parameter('on_record_error', Parameter.Type.STRING, 'later')])


def test_on_record_error_option():
    from exo_bag import recorder
    ns = recorder.build_parser().parse_args(['-o', 'x', '--on-record-error', 'continue'])
    values = {p.name: p.value for p in recorder.overrides_from_args(ns)}
    assert values == {'output': 'x', 'on_record_error': 'continue'}
    with pytest.raises(SystemExit):
        recorder.build_parser().parse_args(['--on-record-error', 'later'])
