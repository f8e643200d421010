"""``wildlive dataset convert LABELME_DIR --out gt.txt``."""

from __future__ import annotations

import argparse

from perception.datasets import LabelmeError, read_labelme_dir, write_mot_gt

from autonomy.cli.errors import CliError


def register(commands: argparse._SubParsersAction) -> None:
    parser = commands.add_parser("dataset", help="prepare benchmark datasets")
    sub = parser.add_subparsers(dest="dataset_command", required=True, metavar="ACTION")
    convert = sub.add_parser(
        "convert",
        help="write MOT ground truth from a folder of LabelMe JSON files (one per frame)",
        description="Each shape's group_id is its track id; the frame number is the last number in the file name.",
    )
    convert.add_argument("labelme_dir", metavar="LABELME_DIR", help="folder of LabelMe .json files")
    convert.add_argument("--out", required=True, help="MOT ground-truth file to write (gt.txt)")
    convert.add_argument(
        "--frame-offset", type=int, default=0, help="added to every frame number (1 for files numbered from 0)"
    )
    convert.set_defaults(func=_convert)


def _convert(args: argparse.Namespace) -> int:
    try:
        sequence = read_labelme_dir(args.labelme_dir, frame_offset=args.frame_offset)
    except LabelmeError as exc:
        raise CliError(str(exc)) from None
    write_mot_gt(sequence, args.out)
    print(
        f"wrote {len(sequence.rows)} boxes of {sequence.num_tracks} tracks over "
        f"{sequence.num_frames} frames ({sequence.num_files} files) to {args.out}"
    )
    return 0
