#include "sim/render/scene_renderer.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numbers>
#include <string>

#include <fmt/format.h>

#include "sim/render/texture.h"

namespace ferret::sim {

absl::Status RenderOptions::Validate() const {
  if (!(depth_noise_base >= 0.0) || !(depth_noise_quadratic >= 0.0)) {
    return absl::InvalidArgumentError(fmt::format("RenderOptions depth noise ({}, {}) must be >= 0",
                                                  depth_noise_base, depth_noise_quadratic));
  }
  if (!(texture_tile > 0.0)) {
    return absl::InvalidArgumentError(
        fmt::format("RenderOptions::texture_tile = {}, must be > 0", texture_tile));
  }
  if (texture_size < 16 || texture_size > 4096) {
    return absl::InvalidArgumentError(
        fmt::format("RenderOptions::texture_size = {}, must be in [16, 4096]", texture_size));
  }
  return absl::OkStatus();
}

namespace {

constexpr double kEps = 1e-9;

// A textured solid: an upright box or an upright cylinder inscribed in its box.
struct Primitive {
  world::Box box;
  bool cylinder = false;
  int label = kPixelNothing;
  Eigen::Matrix3d to_map = Eigen::Matrix3d::Identity();
  // Box faces +x, -x, +y, -y, +z, -z; a cylinder uses 0 (side), 4 (top) and 5 (bottom).
  std::array<perception::Image, 6> faces;
};

struct Hit {
  double t = std::numeric_limits<double>::infinity();
  int face = 0;
  double u = 0.0, v = 0.0;
  Eigen::Vector3d normal_local = Eigen::Vector3d::UnitZ();
};

// The ray (local frame) against the box [-e/2, e/2].
bool IntersectBox(const Eigen::Vector3d& o, const Eigen::Vector3d& d, const Eigen::Vector3d& e,
                  Hit* hit) {
  double t_near = -std::numeric_limits<double>::infinity();
  double t_far = std::numeric_limits<double>::infinity();
  int axis = -1;
  for (int a = 0; a < 3; ++a) {
    const double h = e[a] / 2.0;
    if (std::abs(d[a]) < kEps) {
      if (o[a] < -h || o[a] > h) return false;
      continue;
    }
    double t1 = (-h - o[a]) / d[a];
    double t2 = (h - o[a]) / d[a];
    if (t1 > t2) std::swap(t1, t2);
    if (t1 > t_near) {
      t_near = t1;
      axis = a;
    }
    t_far = std::min(t_far, t2);
    if (t_near > t_far) return false;
  }
  if (axis < 0 || t_near <= kEps || t_near >= hit->t) return false;
  const Eigen::Vector3d p = o + t_near * d;
  const bool positive = d[axis] < 0.0;  // entering through the + face
  hit->t = t_near;
  hit->face = 2 * axis + (positive ? 0 : 1);
  hit->normal_local = Eigen::Vector3d::Zero();
  hit->normal_local[axis] = positive ? 1.0 : -1.0;
  // Texture axes: the first and second of the other two axes, v upwards for side faces.
  const int a1 = axis == 0 ? 1 : 0;
  const int a2 = axis == 2 ? 1 : 2;
  hit->u = p[a1] + e[a1] / 2.0;  // metres along the face
  hit->v = p[a2] + e[a2] / 2.0;
  if (!positive && axis != 2) hit->u = e[a1] - hit->u;  // not mirrored from outside
  return true;
}

bool IntersectCylinder(const Eigen::Vector3d& o, const Eigen::Vector3d& d, const Eigen::Vector3d& e,
                       Hit* hit) {
  const double r = e.x() / 2.0, h = e.z() / 2.0;
  bool found = false;
  const double a = d.x() * d.x() + d.y() * d.y();
  if (a > kEps) {
    const double b = 2.0 * (o.x() * d.x() + o.y() * d.y());
    const double c = o.x() * o.x() + o.y() * o.y() - r * r;
    const double disc = b * b - 4.0 * a * c;
    if (disc >= 0.0) {
      const double t = (-b - std::sqrt(disc)) / (2.0 * a);
      const double z = o.z() + t * d.z();
      if (t > kEps && t < hit->t && std::abs(z) <= h) {
        const Eigen::Vector3d p = o + t * d;
        hit->t = t;
        hit->face = 0;
        hit->normal_local = Eigen::Vector3d(p.x() / r, p.y() / r, 0.0);
        hit->u = (std::atan2(p.y(), p.x()) + std::numbers::pi) * r;  // arc length
        hit->v = z + h;
        found = true;
      }
    }
  }
  if (std::abs(d.z()) > kEps) {
    for (const double cap : {h, -h}) {
      const double t = (cap - o.z()) / d.z();
      if (t <= kEps || t >= hit->t) continue;
      const Eigen::Vector3d p = o + t * d;
      if (p.x() * p.x() + p.y() * p.y() > r * r) continue;
      hit->t = t;
      hit->face = cap > 0.0 ? 4 : 5;
      hit->normal_local = Eigen::Vector3d(0.0, 0.0, cap > 0.0 ? 1.0 : -1.0);
      hit->u = p.x() + r;
      hit->v = p.y() + r;
      found = true;
    }
  }
  return found;
}

std::uint64_t NameSeed(const std::string& name, std::uint64_t seed) {
  std::uint64_t h = 1469598103934665603ULL ^ seed;
  for (const char c : name) h = (h ^ static_cast<unsigned char>(c)) * 1099511628211ULL;
  return h;
}

}  // namespace

struct SceneRenderer::Impl {
  Scene scene;
  RenderOptions options;
  std::vector<Primitive> furniture;
  std::vector<Primitive> objects;  // scene order
  perception::Image floor_texture;

  // Fills the z-buffer with one primitive over the pixels its box can cover.
  void Draw(const Primitive& p, const world::Camera& camera,
            const std::vector<Eigen::Vector3d>& rays, std::vector<Hit>& hits,
            std::vector<const Primitive*>& owner) const;
  RenderedFrame Render(const world::Camera& camera, const std::vector<bool>& present,
                       world::Rng* rng, bool with_floor, bool with_furniture) const;
};

void SceneRenderer::Impl::Draw(const Primitive& p, const world::Camera& camera,
                               const std::vector<Eigen::Vector3d>& rays, std::vector<Hit>& hits,
                               std::vector<const Primitive*>& owner) const {
  const world::Intrinsics& in = camera.intrinsics();
  int u0 = 0, u1 = in.width - 1, v0 = 0, v1 = in.height - 1;
  double umin = 1e18, umax = -1e18, vmin = 1e18, vmax = -1e18;
  bool bounded = true;
  for (int c = 0; c < 8 && bounded; ++c) {
    const Eigen::Vector3d corner = p.box.ToMap(Eigen::Vector3d(
        (c & 1 ? 0.5 : -0.5) * p.box.extents.x(), (c & 2 ? 0.5 : -0.5) * p.box.extents.y(),
        (c & 4 ? 0.5 : -0.5) * p.box.extents.z()));
    double u = 0, v = 0, depth = 0;
    if (!camera.Project(corner, &u, &v, &depth) || depth < 0.02) {
      bounded = false;
      break;
    }
    umin = std::min(umin, u);
    umax = std::max(umax, u);
    vmin = std::min(vmin, v);
    vmax = std::max(vmax, v);
  }
  if (bounded) {
    if (umax < 0 || vmax < 0 || umin > in.width - 1 || vmin > in.height - 1) return;
    u0 = std::max(0, static_cast<int>(std::floor(umin)));
    u1 = std::min(in.width - 1, static_cast<int>(std::ceil(umax)));
    v0 = std::max(0, static_cast<int>(std::floor(vmin)));
    v1 = std::min(in.height - 1, static_cast<int>(std::ceil(vmax)));
  }
  const Eigen::Matrix3d to_local = p.to_map.transpose();
  const Eigen::Vector3d o_local = to_local * (camera.position() - p.box.center);
  const Eigen::Matrix3d cam_to_local = to_local * camera.camera_to_map().linear();
  for (int v = v0; v <= v1; ++v) {
    for (int u = u0; u <= u1; ++u) {
      const std::size_t i = static_cast<std::size_t>(v) * in.width + u;
      const Eigen::Vector3d d_local = cam_to_local * rays[i];
      const bool hit = p.cylinder ? IntersectCylinder(o_local, d_local, p.box.extents, &hits[i])
                                  : IntersectBox(o_local, d_local, p.box.extents, &hits[i]);
      if (hit) owner[i] = &p;
    }
  }
}

RenderedFrame SceneRenderer::Impl::Render(const world::Camera& camera,
                                          const std::vector<bool>& present, world::Rng* rng,
                                          bool with_floor, bool with_furniture) const {
  const world::Intrinsics& in = camera.intrinsics();
  const std::size_t n = static_cast<std::size_t>(in.width) * in.height;
  std::vector<Eigen::Vector3d> rays(n);  // unit directions, camera frame
  for (int v = 0; v < in.height; ++v) {
    for (int u = 0; u < in.width; ++u) {
      rays[static_cast<std::size_t>(v) * in.width + u] =
          Eigen::Vector3d((u - in.cx) / in.fx, (v - in.cy) / in.fy, 1.0).normalized();
    }
  }
  std::vector<Hit> hits(n);
  std::vector<const Primitive*> owner(n, nullptr);
  std::vector<bool> floor_hit(n, false);
  const Eigen::Matrix3d cam_rot = camera.camera_to_map().linear();
  const Eigen::Vector3d origin = camera.position();
  if (with_floor && options.floor && origin.z() > 0.0) {
    for (std::size_t i = 0; i < n; ++i) {
      const double dz = cam_rot.row(2).dot(rays[i]);
      if (dz < -kEps) {
        hits[i].t = -origin.z() / dz;
        floor_hit[i] = true;
      }
    }
  }
  if (with_furniture) {
    for (const Primitive& p : furniture) Draw(p, camera, rays, hits, owner);
  }
  for (std::size_t k = 0; k < objects.size(); ++k) {
    if (!present.empty() && !present[k]) continue;
    Draw(objects[k], camera, rays, hits, owner);
  }

  RenderedFrame out;
  out.image.width = in.width;
  out.image.height = in.height;
  out.image.bgr.assign(n * 3, 0);
  out.cloud.width = static_cast<std::uint32_t>(in.width);
  out.cloud.height = static_cast<std::uint32_t>(in.height);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  out.cloud.points.assign(n, Eigen::Vector3f(nan, nan, nan));
  out.labels.assign(n, kPixelNothing);
  for (std::size_t i = 0; i < n; ++i) {
    const Hit& h = hits[i];
    if (!std::isfinite(h.t)) continue;
    const perception::Image* tex = nullptr;
    double shade = 1.0;
    double tu = 0.0, tv = 0.0;
    if (owner[i] != nullptr) {
      const Primitive& p = *owner[i];
      tex = &p.faces[static_cast<std::size_t>(h.face)];
      const Eigen::Vector3d normal = p.to_map * h.normal_local;
      shade = 0.45 + 0.55 * std::abs(normal.dot(cam_rot * rays[i]));
      // Textures have a physical size: one tile per texture_tile metres, repeated.
      tu = h.u / options.texture_tile;
      tv = h.v / options.texture_tile;
      out.labels[i] = p.label;
    } else if (floor_hit[i]) {
      const Eigen::Vector3d q = origin + h.t * (cam_rot * rays[i]);
      tex = &floor_texture;
      tu = q.x() - std::floor(q.x());  // one tile per square metre
      tv = q.y() - std::floor(q.y());
      shade = 0.45 + 0.55 * std::abs(cam_rot.row(2).dot(rays[i]));
      out.labels[i] = kPixelFloor;
    }
    if (tex != nullptr) {
      const int s = tex->width;
      tu -= std::floor(tu);
      tv -= std::floor(tv);
      const int col = std::clamp(static_cast<int>(tu * s), 0, s - 1);
      const int row = std::clamp(static_cast<int>((1.0 - tv) * s), 0, s - 1);
      const std::uint8_t* texel = &tex->bgr[(static_cast<std::size_t>(row) * s + col) * 3];
      for (int c = 0; c < 3; ++c) {
        out.image.bgr[i * 3 + c] = static_cast<std::uint8_t>(std::min(255.0, texel[c] * shade));
      }
    }
    double z = h.t * rays[i].z();
    if (z < in.min_range || z > in.max_range) continue;
    if (rng != nullptr) {
      const double sigma =
          options.depth_noise_base + options.depth_noise_quadratic * (z - 0.4) * (z - 0.4);
      z += sigma * rng->Normal();
    }
    out.cloud.points[i] = (rays[i] * (z / rays[i].z())).cast<float>();
  }
  return out;
}

SceneRenderer::SceneRenderer(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
SceneRenderer::~SceneRenderer() = default;

absl::StatusOr<std::unique_ptr<SceneRenderer>> SceneRenderer::Create(const Scene& scene,
                                                                     const RenderOptions& options) {
  if (absl::Status s = options.Validate(); !s.ok()) return s;
  if (absl::Status s = scene.Validate(); !s.ok()) return s;
  auto impl = std::make_unique<Impl>();
  impl->scene = scene;
  impl->options = options;
  auto make = [&](const world::Box& box, bool cylinder, int label, const std::string& name,
                  TextureStyle style) {
    Primitive p;
    p.box = box;
    p.cylinder = cylinder;
    p.label = label;
    p.to_map = Eigen::AngleAxisd(box.yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    for (std::size_t f = 0; f < p.faces.size(); ++f) {
      p.faces[f] =
          MakeTexture(NameSeed(name, options.texture_seed) + f, style, options.texture_size);
    }
    return p;
  };
  for (const world::Furniture& f : scene.workspace.furniture) {
    for (const world::Box& b : f.OccluderBoxes()) {
      impl->furniture.push_back(make(b, false, kPixelFurniture, f.name, TextureStyle::kPlain));
    }
  }
  for (std::size_t i = 0; i < scene.objects.size(); ++i) {
    const SceneObject& o = scene.objects[i];
    impl->objects.push_back(make(o.box, o.shape == SceneObject::Shape::kCylinder,
                                 static_cast<int>(i), o.name, TextureStyle::kRich));
  }
  impl->floor_texture =
      MakeTexture(NameSeed("floor", options.texture_seed), TextureStyle::kPlain, 64);
  return std::unique_ptr<SceneRenderer>(new SceneRenderer(std::move(impl)));
}

RenderedFrame SceneRenderer::Render(const world::Camera& camera, const std::vector<bool>& present,
                                    world::Rng* rng) const {
  return impl_->Render(camera, present, rng, true, true);
}

std::vector<perception::Image> SceneRenderer::TargetImages(int count, double distance) const {
  std::vector<perception::Image> out;
  const int target = impl_->scene.TargetIndex();
  if (target < 0 || count <= 0) return out;
  const world::Box& box = impl_->scene.objects[static_cast<std::size_t>(target)].box;
  std::vector<bool> only(impl_->objects.size(), false);
  only[static_cast<std::size_t>(target)] = true;
  const double elevation = 0.35;
  world::Intrinsics photo = impl_->scene.workspace.robot.camera;
  photo.min_range = 0.05;  // a phone focuses close
  distance = std::min(distance, photo.fy * box.extents.maxCoeff() / kMinTargetPixels);
  for (int k = 0; k < count; ++k) {
    const double azimuth = box.yaw + std::numbers::pi + 2.0 * std::numbers::pi * k / count;
    const Eigen::Vector3d eye =
        box.center + distance * Eigen::Vector3d(std::cos(elevation) * std::cos(azimuth),
                                                std::cos(elevation) * std::sin(azimuth),
                                                std::sin(elevation));
    const Eigen::Vector3d z = (box.center - eye).normalized();
    const Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ()).normalized();
    const Eigen::Vector3d y = z.cross(x);
    Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
    pose.linear().col(0) = x;
    pose.linear().col(1) = y;
    pose.linear().col(2) = z;
    pose.translation() = eye;
    const world::Camera camera(pose, photo);
    const RenderedFrame frame = impl_->Render(camera, only, nullptr, false, false);
    int u0 = frame.image.width, v0 = frame.image.height, u1 = -1, v1 = -1;
    for (int v = 0; v < frame.image.height; ++v) {
      for (int u = 0; u < frame.image.width; ++u) {
        if (frame.labels[static_cast<std::size_t>(v) * frame.image.width + u] != target) continue;
        u0 = std::min(u0, u);
        u1 = std::max(u1, u);
        v0 = std::min(v0, v);
        v1 = std::max(v1, v);
      }
    }
    if (u1 < 0) continue;
    const int margin = 4;
    u0 = std::max(0, u0 - margin);
    v0 = std::max(0, v0 - margin);
    u1 = std::min(frame.image.width - 1, u1 + margin);
    v1 = std::min(frame.image.height - 1, v1 + margin);
    perception::Image crop;
    crop.width = u1 - u0 + 1;
    crop.height = v1 - v0 + 1;
    crop.bgr.reserve(static_cast<std::size_t>(crop.width) * crop.height * 3);
    for (int v = v0; v <= v1; ++v) {
      const auto* row =
          &frame.image.bgr[(static_cast<std::size_t>(v) * frame.image.width + u0) * 3];
      crop.bgr.insert(crop.bgr.end(), row, row + static_cast<std::size_t>(crop.width) * 3);
    }
    out.push_back(std::move(crop));
  }
  return out;
}

std::vector<int> SceneRenderer::UnoccludedPixels(const world::Camera& camera, int margin) const {
  std::vector<int> out(impl_->objects.size(), 0);
  world::Intrinsics wide = camera.intrinsics();
  wide.width += 2 * margin;
  wide.height += 2 * margin;
  wide.cx += margin;
  wide.cy += margin;
  const world::Camera grown(camera.camera_to_map(), wide);
  for (std::size_t k = 0; k < impl_->objects.size(); ++k) {
    std::vector<bool> only(impl_->objects.size(), false);
    only[k] = true;
    const RenderedFrame f = impl_->Render(grown, only, nullptr, false, false);
    out[k] = static_cast<int>(std::count(f.labels.begin(), f.labels.end(), static_cast<int>(k)));
  }
  return out;
}

const Scene& SceneRenderer::scene() const { return impl_->scene; }

}  // namespace ferret::sim
