"""The paper's automated video cleaning (App. "Automated Video Data Cleaning"), scored against ground truth.

    geometry.py     the three rules (back-face, head pose, foot-knee), literal and corrected readings, P(v)
    landmarks.py    landmark sources: skeleton projected through the camera, the skinned mesh, MediaPipe
    pose_worker.py  MediaPipe Pose in its own environment (numpy<2), run as a subprocess
    score.py        `motionduet-lite clean`: precision / recall per rule, source and anomaly type; the split

The study that scores the rules on anomalies aimed at each of them is `motionduet-lite study clean_rules`
(studies/clean_rules.py); the control for "filtering helps" is `study filter_control`.

Walkthrough: notebooks/03_cleaning_geometry.ipynb
"""
