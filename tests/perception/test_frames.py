import logging
from fractions import Fraction

import av
import cv2
import numpy as np
import pytest

from perception.frames import CaptureSource, FolderSource, SourceError, VideoFileSource, VideoWriter, open_source


def pattern(index: int, size=(64, 48)) -> np.ndarray:
    image = np.full((size[1], size[0], 3), 40, np.uint8)
    image[10:26, 4 * index : 4 * index + 16] = (255, 128, 0)
    return image


def write_video(path, codec: str, count: int = 10, fps: int = 10):
    container = av.open(str(path), "w")
    stream = container.add_stream(codec, rate=Fraction(fps))
    stream.width, stream.height = 64, 48
    stream.pix_fmt = "yuvj420p" if codec == "mjpeg" else "yuv420p"
    for i in range(count):
        for packet in stream.encode(av.VideoFrame.from_ndarray(pattern(i), format="bgr24")):
            container.mux(packet)
    for packet in stream.encode():
        container.mux(packet)
    container.close()


@pytest.mark.parametrize("suffix,codec", [(".mp4", "libx264"), (".mov", "libx264"), (".mkv", "mjpeg")])
def test_video_file_yields_indexed_timestamped_bgr_frames(tmp_path, suffix, codec):
    path = tmp_path / f"clip{suffix}"
    write_video(path, codec)
    with open_source(path) as source:
        assert isinstance(source, VideoFileSource) and source.fps == pytest.approx(10)
        frames = list(source)
    assert [i for i, _, _ in frames] == list(range(1, 11))
    assert [t for _, t, _ in frames] == pytest.approx([i / 10 for i in range(10)])
    _, _, third = frames[2]
    assert third.shape == (48, 64, 3) and third.dtype == np.uint8
    # The moving block is blue-dominant in BGR order where it was drawn.
    b, g, r = third[18, 8 + 8].astype(int)
    assert b > 200 and r < 60


def test_a_frame_that_fails_to_decode_is_skipped_counted_and_warned(tmp_path, caplog):
    good = tmp_path / "good.mkv"
    write_video(good, "mjpeg")
    data = bytearray(good.read_bytes())
    starts = [i for i in range(len(data) - 1) if data[i] == 0xFF and data[i + 1] == 0xD8]
    data[starts[4] : starts[5] - 8] = bytes(starts[5] - 8 - starts[4])  # wipe the fifth JPEG
    bad = tmp_path / "bad.mkv"
    bad.write_bytes(bytes(data))
    with caplog.at_level(logging.WARNING), open_source(bad) as source:
        indices = [i for i, _, _ in source]
        assert source.decode_errors == 1
    assert indices == [1, 2, 3, 4, 6, 7, 8, 9, 10]
    assert "frame 5 could not be decoded" in caplog.text


def test_folder_is_read_in_name_order_and_skips_unreadable_images(tmp_path, caplog):
    for i in (1, 2, 10):
        cv2.imwrite(str(tmp_path / f"img{i}.png"), pattern(i))
    (tmp_path / "img3.jpg").write_bytes(b"not an image")
    (tmp_path / "notes.txt").write_text("ignored")
    with caplog.at_level(logging.WARNING):
        source = open_source(tmp_path)
        frames = list(source)
    assert isinstance(source, FolderSource)
    assert [p.name for p in source.files] == ["img1.png", "img2.png", "img3.jpg", "img10.png"]
    assert [i for i, _, _ in frames] == [1, 2, 4]
    assert np.array_equal(frames[2][2], pattern(10))
    assert source.decode_errors == 1 and "img3.jpg" in caplog.text


@pytest.mark.parametrize("name", ["absent.mp4", "absent_folder"])
def test_missing_sources_are_named(tmp_path, name):
    with pytest.raises(SourceError, match=name):
        open_source(tmp_path / name)


def test_unreadable_video_and_empty_folder_are_named(tmp_path):
    broken = tmp_path / "broken.mp4"
    broken.write_bytes(b"\x00" * 100)
    with pytest.raises(SourceError, match="broken.mp4"):
        open_source(broken)
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(SourceError, match="empty: no image files"):
        open_source(empty)
    other = tmp_path / "table.csv"
    other.write_text("a,b")
    with pytest.raises(SourceError, match="table.csv: not a video"):
        open_source(other)


def test_camera_index_and_stream_url_go_through_opencv(tmp_path):
    with pytest.raises(SourceError, match="^97: cannot open camera or stream"):
        open_source("97")
    write_video(tmp_path / "clip.mp4", "libx264", count=5)
    with CaptureSource(str(tmp_path / "clip.mp4"), max_failures=2) as source:
        frames = list(source)
    assert [i for i, _, _ in frames] == [1, 2, 3, 4, 5] and source.decode_errors == 0


def test_video_writer_round_trips(tmp_path):
    path = tmp_path / "out.mp4"
    writer = VideoWriter(path, 10)
    for i in range(5):
        writer.write(pattern(i, (65, 49)))  # odd sizes are rounded down
    writer.close()
    frames = list(open_source(path))
    assert len(frames) == 5 and frames[0][2].shape == (48, 64, 3)
