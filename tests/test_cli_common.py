"""Command-line conventions (docs/design.md §11): exit 2 with one line on stderr on usage errors."""

import pytest

from ftcnet.cli import main


def test_unknown_subcommand_exits_2_with_one_line(capsys: pytest.CaptureFixture[str]) -> None:
    code = main(["no-such-command"])
    err = capsys.readouterr().err
    assert code == 2
    assert len(err.strip().splitlines()) == 1
    assert "no-such-command" in err
    assert "Traceback" not in err


def test_no_subcommand_is_usage_error() -> None:
    assert main([]) == 2
