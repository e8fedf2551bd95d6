"""Codec throughput: `python -m nermo_sim.serial.bench`.

Encodes and decodes a 100 Hz robot stream (IMU + joint positions + a 1 Hz hello per
10 ms tick) and reports frames/s, against the baseline measured in the same process:
a bare loop that only slices the same bytes into frames by their known lengths (no
sync search, no CRC, no unpacking). The host needs to decode ~201 frames/s (IMU and joint
positions at 100 Hz, HELLO at 1 Hz) and encode ~105 (commands at 100 Hz, the 5 Hz heartbeat).
"""
import time

from nermo_sim.serial import protocol as P


def stream(ticks: int) -> tuple[bytes, list[int]]:
    w = P.FrameWriter()
    out, sizes = [], []
    for k in range(ticks):
        for f in (w.frame(P.IMU, P.ImuSample(k * 10000, (k % 300, -5, 7), (10, -20, 16384), 0)),
                  w.frame(P.JOINT_POSITIONS, P.JointPositions(k * 10000, tuple(range(-6, 7))))):
            out.append(f)
            sizes.append(len(f))
    return b"".join(out), sizes


def best(fn, reps=5):
    t = []
    for _ in range(reps):
        t0 = time.perf_counter()
        fn()
        t.append(time.perf_counter() - t0)
    return min(t)


def main() -> None:
    ticks = 20000
    data, sizes = stream(ticks)
    n = len(sizes)

    def baseline():
        pos = 0
        for s in sizes:
            bytes(data[pos:pos + s])
            pos += s

    def encode():
        stream(ticks)

    def decode():
        dec = P.StreamDecoder()
        for i in range(0, len(data), 256):        # 256-byte reads, as from a serial port
            dec.feed(data[i:i + 256])
        assert dec.stats.frames == n

    tb, te, td = best(baseline), best(encode), best(decode)
    print(f"{n} frames ({len(data)} bytes), best of 5")
    print(f"baseline slicing : {n / tb:12,.0f} frames/s")
    print(f"encode           : {n / te:12,.0f} frames/s  ({te / tb:.1f}x baseline time)")
    print(f"decode           : {n / td:12,.0f} frames/s  ({td / tb:.1f}x baseline time); "
          f"{n / td / 201:,.0f}x the ~201 frames/s the host decodes")


if __name__ == "__main__":
    import argparse
    argparse.ArgumentParser(prog="python -m nermo_sim.serial.bench", description=__doc__.split("\n\n")[0]).parse_args()
    main()
