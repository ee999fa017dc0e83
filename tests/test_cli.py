import subprocess
import sys

from labkit.cli import SUBCOMMANDS, main


def test_help_lists_every_subcommand(capsys):
    assert main([]) == 0
    out = capsys.readouterr().out
    for name in SUBCOMMANDS:
        assert name in out


def test_help_starts_with_labkit_lab_and_groups_commands_by_audience(capsys):
    from labkit.cli import GROUPS

    assert main([]) == 0
    out = capsys.readouterr().out
    assert "Start with `labkit lab`" in out
    listed = [line.split()[0] for line in out.splitlines() if line.startswith("  ")]
    commands = [n for n in listed if n in SUBCOMMANDS]
    assert commands[0] == "lab" and set(commands) == set(SUBCOMMANDS)
    for title in GROUPS:
        assert f"{title}:" in out
    assert out.index("For students:") < out.index("For instructors:")


def test_console_script_version():
    out = subprocess.run(
        [sys.executable, "-m", "labkit.cli", "--version"],
        capture_output=True,
        text=True,
        check=True,
    )
    assert out.stdout.startswith("labkit ")


def test_every_registered_subcommand_module_exists():
    import importlib.util

    missing = [m for m, _ in SUBCOMMANDS.values() if importlib.util.find_spec(m) is None]
    assert not missing, f"subcommands registered without a module: {missing}"
