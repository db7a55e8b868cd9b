"""Packing numpy arrays into ferret's wire messages, so that robot code never writes bytes:
clouds as little-endian float32 (ferret.v1.PointCloud), depth images (ferret.v1.DepthImage),
images raw or encoded, the camera's pose from a 4x4 matrix, and whole sensor frames and
observations."""

import numpy as np

from ferret._proto import geometry_pb2, observation_pb2


def pack_cloud(points, rgb=None):
    """A PointCloud from an (N, 3) array (unorganized) or an (H, W, 3) one (organized, NaN for
    invalid points), camera frame, metres; `rgb` (same shape with 3 uint8 channels, R G B)
    adds colour (the PCL convention: 0x00RRGGBB reinterpreted as float32)."""
    pts = np.asarray(points, dtype=np.float32)
    if pts.ndim not in (2, 3) or pts.shape[-1] != 3:
        raise ValueError(f"points must be (N, 3) or (H, W, 3), not {pts.shape}")
    cloud = observation_pb2.PointCloud()
    if pts.ndim == 3:
        cloud.height, cloud.width = pts.shape[0], pts.shape[1]
    flat = pts.reshape(-1, 3)
    if rgb is None:
        cloud.encoding = observation_pb2.PointCloud.ENCODING_XYZ_F32
        cloud.data = flat.astype("<f4").tobytes()
        return cloud
    colours = np.asarray(rgb, dtype=np.uint8).reshape(-1, 3)
    if colours.shape[0] != flat.shape[0]:
        raise ValueError(f"{colours.shape[0]} colours for {flat.shape[0]} points")
    packed = (colours[:, 0].astype(np.uint32) << 16) | (colours[:, 1].astype(np.uint32) << 8) \
        | colours[:, 2].astype(np.uint32)
    out = np.empty((flat.shape[0], 4), dtype="<f4")
    out[:, :3] = flat
    out[:, 3] = packed.astype("<u4").view("<f4")
    cloud.encoding = observation_pb2.PointCloud.ENCODING_XYZRGB_F32
    cloud.data = out.tobytes()
    return cloud


def unpack_cloud(cloud):
    """The points of a PointCloud as float32, (H, W, 3) when organized, else (N, 3)."""
    stride = 4 if cloud.encoding == observation_pb2.PointCloud.ENCODING_XYZRGB_F32 else 3
    pts = np.frombuffer(cloud.data, dtype="<f4").reshape(-1, stride)[:, :3]
    if cloud.width and cloud.height:
        return pts.reshape(cloud.height, cloud.width, 3)
    return pts


def pack_image(pixels, order="bgr"):
    """An Image from an (H, W, 3) uint8 array in `order` ("bgr", OpenCV's, or "rgb") or an
    (H, W) one (mono)."""
    px = np.ascontiguousarray(pixels, dtype=np.uint8)
    image = observation_pb2.Image()
    if px.ndim == 2:
        image.encoding = observation_pb2.Image.ENCODING_MONO8
    elif px.ndim == 3 and px.shape[2] == 3:
        image.encoding = (observation_pb2.Image.ENCODING_BGR8 if order == "bgr"
                          else observation_pb2.Image.ENCODING_RGB8)
    else:
        raise ValueError(f"pixels must be (H, W) or (H, W, 3), not {px.shape}")
    image.height, image.width = px.shape[0], px.shape[1]
    image.data = px.tobytes()
    return image


def encoded_image(data, kind="png"):
    """An Image holding an encoded PNG or JPEG file's bytes."""
    image = observation_pb2.Image()
    image.encoding = (observation_pb2.Image.ENCODING_PNG if kind == "png"
                      else observation_pb2.Image.ENCODING_JPEG)
    image.data = bytes(data)
    return image


def pose_from_matrix(matrix):
    """A Pose from a 4x4 homogeneous transform (child to parent)."""
    m = np.asarray(matrix, dtype=np.float64)
    if m.shape != (4, 4):
        raise ValueError(f"a pose is a 4x4 matrix, not {m.shape}")
    r = m[:3, :3]
    # Quaternion from a rotation matrix (Shepperd's method, stable for every rotation).
    trace = np.trace(r)
    if trace > 0:
        s = 2.0 * np.sqrt(trace + 1.0)
        w, x, y, z = 0.25 * s, (r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, \
            (r[1, 0] - r[0, 1]) / s
    else:
        i = int(np.argmax(np.diag(r)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * np.sqrt(1.0 + r[i, i] - r[j, j] - r[k, k])
        q = [0.0, 0.0, 0.0]
        q[i] = 0.25 * s
        q[j] = (r[j, i] + r[i, j]) / s
        q[k] = (r[k, i] + r[i, k]) / s
        w = (r[k, j] - r[j, k]) / s
        x, y, z = q
    pose = geometry_pb2.Pose()
    pose.position.x, pose.position.y, pose.position.z = (float(v) for v in m[:3, 3])
    pose.orientation.w, pose.orientation.x = float(w), float(x)
    pose.orientation.y, pose.orientation.z = float(y), float(z)
    return pose


def sensor_frame(points, bgr, fx, fy, cx, cy, camera_in_base, stamp=0.0):
    """A SensorFrame: the organized (H, W, 3) cloud in the camera's optical frame, its (H, W, 3)
    BGR image (or None), the pinhole intrinsics and the 4x4 pose of the camera in the robot's
    base frame at capture time."""
    pts = np.asarray(points, dtype=np.float32)
    if pts.ndim != 3:
        raise ValueError("a sensor frame's cloud is organized: (H, W, 3)")
    frame = observation_pb2.SensorFrame()
    frame.cloud.CopyFrom(pack_cloud(pts))
    if bgr is not None:
        if np.asarray(bgr).shape[:2] != pts.shape[:2]:
            raise ValueError(f"image {np.asarray(bgr).shape[:2]} and cloud {pts.shape[:2]} differ")
        frame.image.CopyFrom(pack_image(bgr))
    frame.intrinsics.height, frame.intrinsics.width = pts.shape[0], pts.shape[1]
    frame.intrinsics.fx, frame.intrinsics.fy = float(fx), float(fy)
    frame.intrinsics.cx, frame.intrinsics.cy = float(cx), float(cy)
    frame.camera_pose.CopyFrom(pose_from_matrix(camera_in_base))
    frame.stamp = float(stamp)
    return frame


def pack_depth(depth, units="mm"):
    """A DepthImage from an (H, W) array: uint16 millimetres (a depth camera's 16UC1, 0 for no
    reading) with units="mm", or float metres (32FC1, 0 or NaN for no reading) with units="m".
    A sixth of an organized cloud's bytes at 16 bits; the server back-projects it."""
    d = np.asarray(depth)
    if d.ndim != 2:
        raise ValueError(f"a depth image is (H, W), not {d.shape}")
    image = observation_pb2.DepthImage()
    image.height, image.width = d.shape
    if units == "mm":
        if d.dtype != np.uint16:
            raise ValueError(f"millimetre depth is uint16, not {d.dtype}")
        image.encoding = observation_pb2.DepthImage.ENCODING_MONO16_MM
        image.data = d.astype("<u2").tobytes()
    elif units == "m":
        image.encoding = observation_pb2.DepthImage.ENCODING_F32_M
        image.data = d.astype("<f4").tobytes()
    else:
        raise ValueError(f'units must be "mm" or "m", not {units!r}')
    return image


def depth_frame(depth, bgr, fx, fy, cx, cy, camera_in_base, units="mm", stamp=0.0):
    """A SensorFrame carrying an (H, W) depth image (see pack_depth) instead of the cloud,
    otherwise as sensor_frame."""
    frame = observation_pb2.SensorFrame()
    frame.depth.CopyFrom(pack_depth(depth, units))
    shape = (frame.depth.height, frame.depth.width)
    if bgr is not None:
        if np.asarray(bgr).shape[:2] != shape:
            raise ValueError(f"image {np.asarray(bgr).shape[:2]} and depth {shape} differ")
        frame.image.CopyFrom(pack_image(bgr))
    frame.intrinsics.height, frame.intrinsics.width = shape
    frame.intrinsics.fx, frame.intrinsics.fy = float(fx), float(fy)
    frame.intrinsics.cx, frame.intrinsics.cy = float(cx), float(cy)
    frame.camera_pose.CopyFrom(pose_from_matrix(camera_in_base))
    frame.stamp = float(stamp)
    return frame


def observation(base_pose, head_pan=0.0, head_tilt=0.0, lift=0.0, frame=None,
                last_action_id=0):
    """An Observation of the robot's state (base pose (x, y, yaw) in the map, head pan and tilt
    in radians, lift in metres) with a SensorFrame, echoing the last executed action's id."""
    o = observation_pb2.Observation()
    x, y, yaw = base_pose
    o.robot.base_pose.x, o.robot.base_pose.y, o.robot.base_pose.yaw = float(x), float(y), \
        float(yaw)
    o.robot.head_pan, o.robot.head_tilt, o.robot.lift_height = float(head_pan), \
        float(head_tilt), float(lift)
    o.robot.last_action_id = int(last_action_id)
    if frame is not None:
        o.sensor_frame.CopyFrom(frame)
    return o
