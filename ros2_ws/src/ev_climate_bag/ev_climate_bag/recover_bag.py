"""CLI: rebuild a valid bag from a truncated one (``python -m ev_climate_bag.recover_bag``)."""

from __future__ import annotations

import argparse
import sys

from .cli import refuse
from .records import BagError
from .recovery import recover_bag


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(
        prog='python -m ev_climate_bag.recover_bag',
        description='Recover the messages of every complete chunk of a truncated MCAP bag '
                    '(e.g. after the recorder was killed) into a new, valid bag directory.')
    parser.add_argument('src', help='truncated bag directory or .mcap file')
    parser.add_argument('dst', help='new bag directory to create (must not exist)')
    return parser.parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    """Run the recovery; exit 0 on success, 2 on a bad input path or file."""
    args = parse_args(argv)
    try:
        count = recover_bag(args.src, args.dst)
    except (BagError, OSError) as err:
        return refuse('recover_bag', err)
    print(f'recovered {count} messages into {args.dst}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
