"""Planar frames (grey from the Y plane, BGR only where asked) and the detector's canvas."""

from fractions import Fraction

import av
import cv2
import numpy as np
import pytest

from perception.frames import FolderSource, PlanarFrame, VideoFileSource
from perception.pipeline.canvas import CanvasPool, paint
from perception.types import Window, WindowKind


def colourful(index: int, width: int = 320, height: int = 240) -> np.ndarray:
    rng = np.random.default_rng(index)
    image = cv2.resize(rng.integers(0, 256, (height // 8, width // 8, 3), dtype=np.uint8), (width, height))
    cv2.circle(image, (40 + 10 * index, 120), 30, (255, 40, 0), -1)
    return image


@pytest.fixture(scope="module")
def video(tmp_path_factory):
    path = tmp_path_factory.mktemp("planar") / "clip.mp4"
    container = av.open(str(path), "w")
    stream = container.add_stream("libx264", rate=Fraction(10))
    stream.width, stream.height, stream.pix_fmt = 320, 240, "yuv420p"
    for i in range(5):
        for packet in stream.encode(av.VideoFrame.from_ndarray(colourful(i), format="bgr24")):
            container.mux(packet)
    for packet in stream.encode():
        container.mux(packet)
    container.close()
    return path


def test_grey_is_the_y_plane_and_regions_match_pyavs_bgr(video):
    with av.open(str(video)) as container:
        decoded = list(container.decode(video=0))
    yuv = [d.to_ndarray() for d in decoded]  # yuv420p: the Y plane, then U and V
    bgr = [d.to_ndarray(format="bgr24") for d in decoded]
    with VideoFileSource(video) as source:
        planar = list(source.planar())
    assert [i for i, _, _ in planar] == [1, 2, 3, 4, 5]
    for (_, _, frame), y, full in zip(planar, yuv, bgr):
        assert not frame.is_bgr and (frame.width, frame.height) == (320, 240)
        np.testing.assert_array_equal(frame.gray, y[:240])
        # Odd bounds: chroma is shared by 2x2 pixels, so the region is converted on even bounds and cut.
        region = frame.bgr_region(33, 17, 211, 139)
        assert region.shape == (122, 178, 3)
        assert np.abs(region.astype(int) - full[17:139, 33:211]).max() <= 3
        assert np.abs(frame.bgr().astype(int) - full).mean() < 1.5


def test_a_region_outside_the_frame_is_an_error(video):
    with VideoFileSource(video) as source:
        _, _, frame = next(source.planar())
    with pytest.raises(ValueError, match="outside"):
        frame.bgr_region(400, 0, 500, 100)


def test_yuv_planes_must_be_420_shaped():
    with pytest.raises(ValueError, match="yuv420p"):
        PlanarFrame.from_yuv420(np.zeros((4, 6), np.uint8), np.zeros((2, 2), np.uint8), np.zeros((2, 2), np.uint8))


def test_the_canvas_holds_bgr_only_inside_the_windows(video):
    with VideoFileSource(video) as source:
        _, _, frame = next(source.planar())
    full = frame.bgr()
    pool = CanvasPool(320, 240)
    windows = [Window(10, 20, 100, 80, WindowKind.BORDER), Window(250, 200, 100, 100, WindowKind.TRACK)]
    canvas = paint(frame, windows, pool.take())
    inside = np.zeros((240, 320), bool)
    inside[20:100, 10:110] = True
    inside[200:240, 250:320] = True
    np.testing.assert_array_equal(canvas[inside], full[inside])
    assert not canvas[~inside].any()
    pool.give(canvas)
    assert pool.take() is canvas and pool.allocated == 1
    whole = paint(frame, [Window(0, 0, 320, 240, WindowKind.FULL)], pool.take())
    np.testing.assert_array_equal(whole, full)


def test_image_folders_give_bgr_backed_planar_frames(tmp_path):
    for i in range(3):
        cv2.imwrite(str(tmp_path / f"{i:03d}.png"), colourful(i))
    frames = list(FolderSource(tmp_path).planar())
    assert [i for i, _, _ in frames] == [1, 2, 3]
    _, _, frame = frames[1]
    assert frame.is_bgr
    np.testing.assert_array_equal(frame.bgr(), colourful(1))
    np.testing.assert_array_equal(frame.gray, cv2.cvtColor(colourful(1), cv2.COLOR_BGR2GRAY))
    assert paint(frame, [Window(0, 0, 64, 64, WindowKind.BORDER)], np.zeros((240, 320, 3), np.uint8)) is not None
