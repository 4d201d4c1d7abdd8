"""The controller process's shutdown flush: bounded, and a warning when readers did not ack."""

from types import SimpleNamespace

from exo_control import controller_node


class _Pub:
    def __init__(self, acked):
        self.acked, self.asked = acked, []

    def wait_for_all_acked(self, timeout):
        self.asked.append(timeout.nanoseconds)
        return self.acked


class _Logger:
    def __init__(self):
        self.warnings = []

    def warning(self, text):
        self.warnings.append(text)


def _node(acked, logger):
    return SimpleNamespace(cmd_pub=_Pub(acked), state_pub=_Pub(acked), gain_pub=_Pub(acked),
                           get_logger=lambda: logger)


def test_flush_waits_within_the_bound_and_is_quiet_when_acknowledged():
    logger = _Logger()
    nodes = [_node(True, logger), _node(True, logger)]
    controller_node._flush(nodes)
    assert logger.warnings == []
    asked = [t for n in nodes for p in (n.cmd_pub, n.state_pub, n.gain_pub) for t in p.asked]
    assert len(asked) == 6
    assert 0 < max(asked) <= controller_node.ACK_TIMEOUT_S * 1e9


def test_flush_warns_once_when_a_reader_did_not_acknowledge():
    logger = _Logger()
    controller_node._flush([_node(False, logger), _node(True, logger)])
    assert len(logger.warnings) == 1
    assert 'not every reader acknowledged' in logger.warnings[0]
    assert 'a recorder may miss the end of the run' in logger.warnings[0]


def test_flush_bound_is_inside_the_launch_sigterm_timeout():
    assert controller_node.ACK_TIMEOUT_S < 5.0  # the launch's default sigterm_timeout
