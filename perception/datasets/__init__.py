"""Readers that turn published dataset annotations into MOT ground truth."""

from perception.datasets.labelme import LabelmeError, LabelmeSequence, read_labelme_dir, write_mot_gt

__all__ = ["LabelmeError", "LabelmeSequence", "read_labelme_dir", "write_mot_gt"]
