"""MediaPipe pose on saved frames; runs inside the separate pose environment (mediapipe==0.10.21, numpy<2).

    <pose-venv>/bin/python pose_worker.py IN.npz OUT.npz

IN.npz: frames (M, H, W, 3) uint8 RGB. OUT.npz: world (M, 33, 3) metres (MediaPipe axes: x right, y down,
z away from the camera, origin between the hips), image (M, 33, 3) normalised image x, y and relative depth,
visibility (M, 33), detected (M,) bool, seconds (total inference time). Only the standard library, numpy and
mediapipe are imported, so the script never loads the main package. model_complexity=1 is the only pose
model the wheel ships (0 and 2 try to download). Called by motionduet_lite.clean.landmarks.run_mediapipe.
"""
import sys
import time

import numpy as np


def main(src: str, dst: str) -> None:
    import mediapipe as mp
    frames = np.load(src, allow_pickle=False)["frames"]
    M = len(frames)
    world = np.full((M, 33, 3), np.nan, np.float32)
    image = np.full((M, 33, 3), np.nan, np.float32)
    vis = np.zeros((M, 33), np.float32)
    detected = np.zeros(M, bool)
    with mp.solutions.pose.Pose(static_image_mode=True, model_complexity=1, enable_segmentation=False) as pose:
        t0 = time.perf_counter()
        for i, frame in enumerate(frames):
            res = pose.process(np.ascontiguousarray(frame))
            if res.pose_world_landmarks is None:
                continue
            detected[i] = True
            world[i] = [(p.x, p.y, p.z) for p in res.pose_world_landmarks.landmark]
            image[i] = [(p.x, p.y, p.z) for p in res.pose_landmarks.landmark]
            vis[i] = [p.visibility for p in res.pose_landmarks.landmark]
        seconds = time.perf_counter() - t0
    np.savez(dst, world=world, image=image, visibility=vis, detected=detected, seconds=seconds)


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit("usage: pose_worker.py IN.npz OUT.npz")
    main(sys.argv[1], sys.argv[2])
