"""``python -m gyrofuse_py {baselines,ghof,train,export,quantize,predict,sizes,loss-ceiling,oracle,shift-probe,brakes} ...``: the commands of this package."""

from __future__ import annotations

import sys


def main(argv: list[str] | None = None) -> int:
    """Dispatches to the subcommand named by the first argument; returns the exit status."""
    args = sys.argv[1:] if argv is None else argv
    usage = "usage: python -m gyrofuse_py {baselines,ghof,train,export,quantize,predict,sizes,loss-ceiling,oracle,shift-probe,brakes} [options]  (-h after a command for help)"
    if not args or args[0] in ("-h", "--help"):
        print(usage)
        return 0 if args else 2
    command, rest = args[0], args[1:]
    if command == "baselines":
        from . import baselines

        return baselines.main(rest)
    if command == "ghof":
        from . import ghof

        return ghof.main(rest)
    if command == "loss-ceiling":
        from .net import ceiling

        return ceiling.main(rest)
    if command == "brakes":
        from .diagnostics import brakes

        return brakes.main(rest)
    if command == "shift-probe":
        from .net import shift_probe

        return shift_probe.main(rest)
    if command in ("train", "export", "quantize", "predict", "sizes", "oracle"):
        import importlib

        return importlib.import_module(f".net.{command}", __package__).main(rest)
    print(f"unknown command {command!r}\n{usage}", file=sys.stderr)
    return 2


if __name__ == "__main__":
    sys.exit(main())
