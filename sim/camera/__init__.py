"""The onboard camera: rendered runway scene, imaging conditions, video (see README.md).

Importing this package does not touch OpenGL; ``sim.camera.renderer`` chooses the
platform when a CameraRenderer is created.
"""
