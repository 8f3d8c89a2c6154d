"""The demo's configuration, and what its package imports."""
import subprocess
import sys

from arreg.app.demo import DemoConfig


def test_seeds_are_distinct_per_step():
    seeds = DemoConfig(seed=3).seeds()
    assert len(set(seeds.values())) == len(seeds)
    assert DemoConfig(seed=3).seeds() == seeds


def test_the_demo_does_not_import_the_command_line():
    """The demo calls the library: importing it loads neither the CLI nor a command module."""
    code = ("import sys, arreg.app.demo, arreg.app.demo.steps, arreg.app.demo.summary; "
            "print(sorted(m for m in sys.modules if m == 'arreg.app.cli' or m.startswith('arreg.app.commands')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"
