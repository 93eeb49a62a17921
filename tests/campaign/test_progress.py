"""The progress report: plain lines off a terminal, a rich bar on one."""

from __future__ import annotations

import io

from ftcnet.progress import CampaignProgress


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_plain_lines_count_done_failed_and_simulated_seconds() -> None:
    out = io.StringIO()
    p = CampaignProgress(3, stream=out, every_s=0.0)
    p.update(True, 10.0)
    p.update(False, None)
    p.update(True, 10.0)
    p.close()
    lines = out.getvalue().splitlines()
    assert len(lines) == 4  # one per run (every_s = 0), and the last one
    assert lines[0].startswith("campaign: 1/3 runs done, 0 failed")
    assert lines[-1].startswith("campaign: 3/3 runs done, 1 failed")
    assert "ETA 0 s" in lines[-1] and "sim-s/s" in lines[-1]
    assert p.simulated_s == 20.0


def test_a_terminal_gets_the_rich_bar_and_a_disabled_report_writes_nothing() -> None:
    tty = _Terminal()
    p = CampaignProgress(2, stream=tty)
    assert p._rich is not None
    p.update(True, 5.0)
    p.update(True, 5.0)
    p.close()
    assert "2/2" in tty.getvalue() and "0 failed" in tty.getvalue()
    quiet = io.StringIO()
    q = CampaignProgress(2, stream=quiet, enabled=False)
    q.update(True, 1.0)
    q.close()
    assert quiet.getvalue() == ""
