"""State estimation: the position/velocity Kalman filter fusing motion capture and IMU."""
