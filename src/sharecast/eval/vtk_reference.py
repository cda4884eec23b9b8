"""VTK's CPU ray caster on sharecast's pre-classified volume: the reference renderer.

VTK is optional (the ``bench`` extra) and imported lazily: :func:`vtk_version` says
whether it is installed, and nothing here imports it at module import time.

:class:`VtkRenderer` gives ``vtkFixedPointVolumeRayCastMapper`` **the same pre-classified
volume** sharecast renders (RGB = the shaded colour C_v, opacity A_v), the same world step,
camera and image size:

* headless through EGL (``VTK_DEFAULT_OPENGL_WINDOW=vtkEGLRenderWindow``, set when this
  module is imported, before vtk is; set it to ``vtkOSOpenGLRenderWindow`` yourself to use
  OSMesa), off-screen; the render window only displays the finished CPU image;
* input: a 4-component ``unsigned char`` ``vtkImageData`` (R, G, B = C_v,
  A = round(255·A_v)) with ``IndependentComponentsOff``: the mapper uses RGB directly and
  the 4th component through the scalar opacity function, here the identity ramp
  0..255 → 0..1; shading off (the colours are already shaded), linear interpolation;
* sample distance = sharecast's step, ``ScalarOpacityUnitDistance`` = step (so VTK's
  opacity correction ``1 − (1 − a)^(step / unit)`` is the identity, as in sharecast),
  auto-adjust off, image sample distance 1, no geometry intermixing, ``threads`` threads;
* the space-leaping volume is built single-threaded at set-up (a VTK bug with dependent
  components and several threads skips whole regions: :meth:`VtkRenderer._build_space_leaping`),
  and the mapper's thread count is set again afterwards (a render under the global
  maximum lowers it for good);
* camera: position = eye, focal point = target, view up, view angle = fov_y (vertical),
  a clipping range enclosing the whole volume; black background.

VTK stops a ray once its remaining transparency drops below 255/32768 (:data:`VTK_TAU`),
against sharecast's τ = 5·10⁻⁷ (what SR-MPVR needs to stay exact), so sharecast composites
more samples per opaque ray.
"""

from __future__ import annotations

import importlib
import os
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from ..classify import RGBAVolume
    from ..render import Camera

os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")  # before vtk import

#: VTK's fixed-point mapper keeps the remaining transparency T in 15-bit fixed point and
#: stops a ray once it drops below 0xff (``VTKKWRCHelper_CompositeColorAndCheckEarlyTermination``
#: in vtkFixedPointVolumeRayCastHelper.h): T < 255/32768 ≈ 7.8e-3.
VTK_TAU = 255.0 / 32768.0


def vtk_version() -> str | None:
    """VTK's version string, or None when VTK is not installed."""
    try:
        import vtk
    except ImportError:
        return None
    return str(vtk.vtkVersion.GetVTKVersion())


def window_kind() -> str:
    """The class of render window VTK creates here (e.g. ``vtkEGLRenderWindow``)."""
    import vtk

    return type(vtk.vtkRenderWindow()).__name__


def clipping_range(camera: Camera, rgba: RGBAVolume) -> tuple[float, float]:
    """Near/far distances along the view direction that enclose the whole volume box."""
    nz, ny, nx = rgba.alpha.shape
    lo = np.asarray(rgba.origin, dtype=np.float64)
    ext = np.array([nx - 1, ny - 1, nz - 1]) * np.asarray(rgba.spacing)
    corners = lo + ext * np.array([[i, j, k] for i in (0, 1) for j in (0, 1) for k in (0, 1)])
    f, _, _ = camera.basis()
    depth = (corners - np.asarray(camera.eye)) @ f
    dmax = float(depth.max())
    near = max(float(depth.min()) * 0.5, dmax * 1e-4)
    return near, dmax * 1.05 + 1.0


class VtkRenderer:
    """The fixed-point CPU ray caster on a dependent 4-component uchar volume, off-screen.

    ``renderer()`` renders one frame (the call to time); :meth:`image` reads it back.
    """

    def __init__(self, rgba: RGBAVolume, camera: Camera, step: float, threads: int) -> None:
        import vtk

        numpy_support: Any = importlib.import_module("vtkmodules.util.numpy_support")

        self.vtk = vtk
        nz, ny, nx = rgba.alpha.shape
        rgba4 = np.empty((nz, ny, nx, 4), dtype=np.uint8)
        rgba4[..., :3] = rgba.rgb
        rgba4[..., 3] = np.clip(np.round(255.0 * rgba.alpha), 0, 255).astype(np.uint8)
        img = vtk.vtkImageData()
        img.SetDimensions(nx, ny, nz)  # VTK points: x fastest, as our [z, y, x] C order
        img.SetSpacing(*rgba.spacing)
        img.SetOrigin(*rgba.origin)
        arr = numpy_support.numpy_to_vtk(
            rgba4.reshape(-1, 4), deep=True, array_type=vtk.VTK_UNSIGNED_CHAR
        )
        arr.SetName("rgba")
        img.GetPointData().SetScalars(arr)
        del rgba4

        mapper = vtk.vtkFixedPointVolumeRayCastMapper()
        mapper.SetInputData(img)
        mapper.SetBlendModeToComposite()
        mapper.AutoAdjustSampleDistancesOff()
        mapper.LockSampleDistanceToInputSpacingOff()
        mapper.SetSampleDistance(step)
        mapper.SetInteractiveSampleDistance(step)
        mapper.SetImageSampleDistance(1.0)
        mapper.IntermixIntersectingGeometryOff()
        mapper.SetNumberOfThreads(threads)

        prop = vtk.vtkVolumeProperty()
        prop.IndependentComponentsOff()
        prop.ShadeOff()
        prop.SetInterpolationTypeToLinear()
        ramp = vtk.vtkPiecewiseFunction()
        ramp.AddPoint(0.0, 0.0)
        ramp.AddPoint(255.0, 1.0)
        prop.SetScalarOpacity(ramp)
        prop.SetScalarOpacityUnitDistance(step)

        volume = vtk.vtkVolume()
        volume.SetMapper(mapper)
        volume.SetProperty(prop)

        ren = vtk.vtkRenderer()
        ren.SetBackground(0.0, 0.0, 0.0)
        ren.AddVolume(volume)
        win = vtk.vtkRenderWindow()
        win.SetOffScreenRendering(1)
        win.SetMultiSamples(0)
        win.AddRenderer(ren)
        win.SetSize(camera.width, camera.height)

        cam = ren.GetActiveCamera()
        cam.SetPosition(*camera.eye)
        cam.SetFocalPoint(*camera.target)
        cam.SetViewUp(*camera.up)
        if camera.projection == "parallel":
            cam.ParallelProjectionOn()
            cam.SetParallelScale(camera.parallel_scale)
        else:
            cam.ParallelProjectionOff()
            cam.SetViewAngle(camera.fov_y)
        cam.SetClippingRange(*clipping_range(camera, rgba))

        self.mapper, self.renderer, self.window, self.camera_obj = mapper, ren, win, cam
        self.keep = (img, arr, prop, ramp, volume)  # VTK objects stay alive with us
        self.size = (camera.width, camera.height)
        self.threads = threads
        self._build_space_leaping()

    def _build_space_leaping(self) -> None:
        """First render with one thread, so VTK's space-leaping min-max volume is right.

        VTK's ``vtkVolumeRayCastSpaceLeapingImageFilter`` offsets its input pointer for a
        thread's sub-extent by ``nComponents`` (1 for dependent components) instead of the
        4 components per voxel, so with several threads the blocks of all but the first
        piece get the min/max opacity of the wrong voxels and whole regions are skipped
        (seen as a hole through the bonsai's pot). The volume is built once per input
        and reused, so building it single-threaded costs nothing in the timed renders,
        which use all the mapper's threads. (A render under the global maximum lowers the
        mapper's own thread count for good, so it is set again afterwards.)
        """
        mt = self.vtk.vtkMultiThreader
        old = mt.GetGlobalMaximumNumberOfThreads()
        mt.SetGlobalMaximumNumberOfThreads(1)
        try:
            self.window.Render()
        finally:
            mt.SetGlobalMaximumNumberOfThreads(old)
            self.mapper.SetNumberOfThreads(self.threads)
        if self.mapper.GetNumberOfThreads() != self.threads:
            raise RuntimeError(
                f"VTK runs {self.mapper.GetNumberOfThreads()} threads, "
                f"not the {self.threads} asked for"
            )

    def __call__(self) -> None:
        self.window.Render()

    def image(self) -> np.ndarray:
        """The displayed image over black, uint8 (H, W, 3), row 0 at the top."""
        numpy_support: Any = importlib.import_module("vtkmodules.util.numpy_support")

        grab = self.vtk.vtkWindowToImageFilter()
        grab.SetInput(self.window)
        grab.SetInputBufferTypeToRGB()
        grab.ReadFrontBufferOff()
        grab.ShouldRerenderOff()  # read the last rendered frame, do not render again
        grab.Update()
        out = grab.GetOutput()
        w, h = out.GetDimensions()[:2]
        a = numpy_support.vtk_to_numpy(out.GetPointData().GetScalars()).reshape(h, w, -1)
        return np.ascontiguousarray(a[::-1, :, :3])  # VTK's row 0 is the bottom
