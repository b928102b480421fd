"""The paper's automated video cleaning (App. "Automated Video Data Cleaning"), scored against ground truth.

    geometry.py     the three rules (back-face, head pose, foot-knee), literal and corrected readings, P(v)
    landmarks.py    landmark sources: skeleton projected through the camera, the skinned mesh, MediaPipe
    pose_worker.py  MediaPipe Pose in its own environment (numpy<2), run as a subprocess
    score.py        `motionduet-lite clean`: precision / recall per rule, source and anomaly type; the split
    study.py        `motionduet-lite clean-study`: anomalies aimed at each rule, what each rule can see by
                    construction, counts, lift over the clean rejection rate, the window x rho ceiling

Walkthrough: notebooks/03_cleaning_geometry.ipynb
"""
