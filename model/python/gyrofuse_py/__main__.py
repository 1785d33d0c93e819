"""``python -m gyrofuse_py COMMAND ...``: the commands of this package, each a module's ``main``."""

from __future__ import annotations

import importlib
import sys

COMMANDS = {
    "baselines": "baselines",
    "ghof": "ghof",
    "train": "training.train",
    "export": "training.export",
    "quantize": "training.quantize",
    "predict": "training.predict",
    "sizes": "diagnostics.sizes",
    "loss-ceiling": "diagnostics.ceiling",
    "oracle": "diagnostics.oracle",
    "shift-probe": "diagnostics.shift_probe",
    "brakes": "diagnostics.brakes",
    "hd-alone": "diagnostics.hd_alone",
    "evidence": "diagnostics.evidence",
}
"""Command → module (relative to this package). Imported only when named: the baselines and the
converter need neither PyTorch nor onnx."""


def main(argv: list[str] | None = None) -> int:
    """Dispatches to the subcommand named by the first argument; returns the exit status."""
    args = sys.argv[1:] if argv is None else argv
    usage = f"usage: python -m gyrofuse_py {{{','.join(COMMANDS)}}} [options]  (-h after a command for help)"
    if not args or args[0] in ("-h", "--help"):
        print(usage)
        return 0 if args else 2
    command, rest = args[0], args[1:]
    if command not in COMMANDS:
        print(f"unknown command {command!r}\n{usage}", file=sys.stderr)
        return 2
    return importlib.import_module(f".{COMMANDS[command]}", __package__).main(rest)


if __name__ == "__main__":
    sys.exit(main())
