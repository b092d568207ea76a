"""PyAV (Debian python3-av) as the independent judge of d3p's video code (interop/video.h).

  video_judge.py write DIR
      Writes MP4s as LeRobot does, through PyAV: av1_96x64.mp4 (libsvtav1, g=2, crf=30) and
      h264_128x128.mp4 (libx264 with its default B-frames, g=12), and h264_96x64.mkv
      (Matroska: no frame count in the header), each with NAME.rgb next to it: the source
      frames, [n, h, w, 3] uint8. Prints one line per file.
  video_judge.py check FILE RAW CODEC WIDTH HEIGHT FPS GOP
      Decodes FILE (written by d3p) with PyAV and compares it with RAW (the source frames,
      [n, h, w, 3] uint8): codec name, pix_fmt yuv420p, size, frame rate, frame count, pts =
      index in the stream's time base, a keyframe exactly every GOP frames when GOP > 0 (and
      frame 0 always), PSNR >= 30 dB per frame and frame identity (the nearest source frame
      is the right one). Prints the PSNRs; exits 1 with the reasons when anything fails.

Run with /usr/bin/python3 (Debian's python3-av imports only there).
"""
import fractions
import os
import sys

os.environ.setdefault("SVT_LOG", "-2")  # SVT-AV1 prints its banner to stderr otherwise
import av  # noqa: E402
import numpy as np  # noqa: E402


def pattern(w, h, i):
    """Frame i: a gradient that drifts with i, the bits of i as 8 dark/light 8x8 blocks on
    the top row, and a square that moves with i (as video_test.cc's Pattern)."""
    y, x = np.mgrid[0:h, 0:w]
    img = np.empty((h, w, 3), np.uint8)
    img[..., 0] = np.minimum(255, x * 160 // max(1, w - 1) + 3 * i)
    img[..., 1] = 40 + y * 160 // max(1, h - 1)
    img[..., 2] = 96 + (i * 7) % 64
    b = 8
    for bit in range(8):
        img[0:b, bit * b:(bit + 1) * b] = 184 if (i >> bit) & 1 else 72
    sx = (i * 5) % max(1, w - 16)
    img[h // 2:h // 2 + 16, sx:sx + 16] = (200, 110, 110)
    return img


def write(out_dir):
    os.makedirs(out_dir, exist_ok=True)
    jobs = [("av1_96x64", "mp4", "libsvtav1", 96, 64, 30, {"g": "2", "crf": "30"}),
            ("h264_128x128", "mp4", "libx264", 128, 128, 30, {"g": "12", "crf": "23"}),
            # Matroska has no frame count in its header: d3p counts the packets.
            ("h264_96x64", "mkv", "libx264", 96, 64, 30, {"g": "8", "crf": "23"})]
    for name, ext, codec, w, h, fps, options in jobs:
        n = 30
        frames = np.stack([pattern(w, h, i) for i in range(n)])
        frames.tofile(os.path.join(out_dir, name + ".rgb"))
        box = av.open(os.path.join(out_dir, name + "." + ext), "w")
        stream = box.add_stream(codec, rate=fps)
        stream.width, stream.height, stream.pix_fmt = w, h, "yuv420p"
        stream.options = options
        for i in range(n):
            frame = av.VideoFrame.from_ndarray(frames[i], format="rgb24")
            for packet in stream.encode(frame):
                box.mux(packet)
        for packet in stream.encode():
            box.mux(packet)
        box.close()
        # The judge's own view of what it wrote: the B-frames that make seeking interesting.
        box = av.open(os.path.join(out_dir, name + "." + ext))
        types = "".join(f.pict_type.name for f in box.decode(box.streams.video[0]))
        box.close()
        print(f"{name}.{ext}: {n} frames {w}x{h} {codec} {options} pict types {types}")


def psnr(a, b):
    mse = np.mean((a.astype(np.float64) - b.astype(np.float64)) ** 2)
    return 99.0 if mse == 0 else 10 * np.log10(255.0 ** 2 / mse)


def check(path, raw, codec, w, h, fps, gop):
    errors = []
    box = av.open(path)
    stream = box.streams.video[0]
    ctx = stream.codec_context
    source = np.fromfile(raw, np.uint8).reshape(-1, h, w, 3)
    n = source.shape[0]
    decoders = {"av1": ("libdav1d", "libaom-av1", "av1"), "h264": ("h264",), "hevc": ("hevc",)}
    tags = {"av1": ("av01",), "h264": ("avc1",), "hevc": ("hev1", "hvc1")}
    if ctx.codec.name not in decoders.get(codec, (codec,)):
        errors.append(f"decoded by {ctx.codec.name}, expected a {codec} decoder")
    if ctx.codec_tag not in tags.get(codec, ()):
        errors.append(f"codec tag {ctx.codec_tag!r}, expected one of {tags.get(codec)}")
    if ctx.pix_fmt != "yuv420p":
        errors.append(f"pix_fmt {ctx.pix_fmt}")
    if (ctx.width, ctx.height) != (w, h):
        errors.append(f"size {ctx.width}x{ctx.height}")
    if abs(float(stream.average_rate) - fps) > 1e-3:
        errors.append(f"average_rate {stream.average_rate}, expected {fps}")
    if stream.frames != n:
        errors.append(f"header frame count {stream.frames}, expected {n}")
    tb = stream.time_base
    psnrs = []
    count = 0
    for k, frame in enumerate(box.decode(stream)):
        count += 1
        t = fractions.Fraction(frame.pts) * tb
        index = t * fractions.Fraction(fps).limit_denominator(100000)
        if index != k:
            errors.append(f"frame {k}: pts {frame.pts} (x {tb}) is index {float(index)}")
        if gop > 0:
            want_key = k % gop == 0
            if bool(frame.key_frame) != want_key:
                errors.append(f"frame {k}: key_frame {frame.key_frame}, gop {gop}")
        elif k == 0 and not frame.key_frame:
            errors.append("frame 0 is not a keyframe")
        img = frame.to_ndarray(format="rgb24")
        if k < n:
            p = psnr(img, source[k])
            psnrs.append(p)
            if p < 30:
                errors.append(f"frame {k}: PSNR {p:.2f} dB < 30")
            mse = [np.mean((img.astype(np.float64) - s) ** 2) for s in source]
            if int(np.argmin(mse)) != k:
                errors.append(f"frame {k}: nearest source frame is {int(np.argmin(mse))}")
    box.close()
    if count != n:
        errors.append(f"decoded {count} frames, expected {n}")
    print(f"{os.path.basename(path)}: {count} frames {ctx.codec.name} {ctx.pix_fmt} "
          f"{w}x{h} @ {stream.average_rate}, PSNR min {min(psnrs or [0]):.2f} "
          f"mean {np.mean(psnrs or [0]):.2f} dB")
    for e in errors[:20]:
        print("  FAIL", e)
    return 1 if errors else 0


def main(argv):
    if len(argv) == 3 and argv[1] == "write":
        write(argv[2])
        return 0
    if len(argv) == 9 and argv[1] == "check":
        return check(argv[2], argv[3], argv[4], int(argv[5]), int(argv[6]), float(argv[7]),
                     int(argv[8]))
    print(__doc__, file=sys.stderr)
    return 2


if __name__ == "__main__":
    sys.exit(main(sys.argv))
