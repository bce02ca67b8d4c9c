"""Shared helpers: the repository, the CLI binary to compare against, the examples."""

import importlib.util
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]

# Lavapipe warns without a private runtime directory.
if not os.environ.get("XDG_RUNTIME_DIR"):
    runtime = tempfile.mkdtemp(prefix="skytrack-xdg-")
    os.chmod(runtime, 0o700)
    os.environ["XDG_RUNTIME_DIR"] = runtime


def cli_binary():
    """The `skytrack` CLI: $SKYTRACK_BIN, else the workspace's release build (built here with
    cargo when missing, as the package itself was)."""
    given = os.environ.get("SKYTRACK_BIN")
    if given:
        return Path(given)
    built = REPO / "target" / "release" / "skytrack"
    if not built.exists() and shutil.which("cargo"):
        print("building the skytrack CLI to compare against (cargo build --release)")
        subprocess.run(["cargo", "build", "--release", "--bin", "skytrack"], cwd=REPO,
                       check=True)
    return built if built.exists() else None


@pytest.fixture(scope="session")
def cli():
    """Runs the CLI with arguments; returns the completed process (fails the test on error)."""
    binary = cli_binary()
    if binary is None:
        pytest.fail("the skytrack CLI is needed to compare against: install cargo, or build it "
                    "elsewhere and set SKYTRACK_BIN")

    def run(*args):
        done = subprocess.run([str(binary), *map(str, args)], capture_output=True, text=True,
                              cwd=REPO)
        assert done.returncode == 0, done.stderr
        return done

    return run


def only_folder(parent):
    """The one run folder under `parent`."""
    folders = [p for p in Path(parent).iterdir() if p.is_dir()]
    assert len(folders) == 1, folders
    return folders[0]


def example(name):
    """A module of examples/python, imported from its file."""
    path = REPO / "examples" / "python" / f"{name}.py"
    spec = importlib.util.spec_from_file_location(f"example_{name}", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module
