#include "hdmnet/sim/raycaster.h"

#include <embree3/rtcore.h>

#include <cstring>
#include <mutex>
#include <string>

#include "hdmnet/core/error.h"

namespace hdmnet::sim {

namespace {

struct DeviceErrors {
  std::mutex mutex;
  std::string first;
};

void on_embree_error(void* user, RTCError code, const char* str) {
  auto* errors = static_cast<DeviceErrors*>(user);
  std::lock_guard<std::mutex> lock(errors->mutex);
  if (errors->first.empty())
    errors->first = "Embree error " + std::to_string(static_cast<int>(code)) + ": " + (str ? str : "");
}

// Copies a mesh's vertices and indices into a new Embree triangle geometry at time step `slot`.
void fill_vertices(RTCGeometry geom, const TriangleMesh& mesh, unsigned slot) {
  auto* v = static_cast<float*>(rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, slot, RTC_FORMAT_FLOAT3,
                                                        3 * sizeof(float), mesh.vertices.size()));
  if (!v) throw Error("Embree: cannot allocate a vertex buffer of " + std::to_string(mesh.vertices.size()));
  std::memcpy(v, mesh.vertices.data(), mesh.vertices.size() * 3 * sizeof(float));
}

void fill_indices(RTCGeometry geom, const TriangleMesh& mesh) {
  auto* idx = static_cast<uint32_t*>(rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                                             3 * sizeof(uint32_t), mesh.triangles.size()));
  if (!idx) throw Error("Embree: cannot allocate an index buffer of " + std::to_string(mesh.triangles.size()));
  std::memcpy(idx, mesh.triangles.data(), mesh.triangles.size() * 3 * sizeof(uint32_t));
}

}  // namespace

struct DynamicScene::Impl {
  RTCScene scene = nullptr;
  std::vector<Material> materials;
  std::vector<float> albedo;
  ~Impl() {
    if (scene) rtcReleaseScene(scene);
  }
};

DynamicScene::DynamicScene() : impl_(std::make_unique<Impl>()) {}
DynamicScene::~DynamicScene() = default;
std::size_t DynamicScene::num_triangles() const { return impl_->materials.size(); }

struct RayCaster::Impl {
  DeviceErrors errors;
  RTCDevice device = nullptr;
  RTCScene scene = nullptr;
  std::vector<Material> materials;
  std::vector<float> albedo;

  void check(const char* what) {
    std::lock_guard<std::mutex> lock(errors.mutex);
    if (!errors.first.empty()) throw Error(std::string(what) + ": " + errors.first);
  }
  ~Impl() {
    if (scene) rtcReleaseScene(scene);
    if (device) rtcReleaseDevice(device);
  }
};

RayCaster::RayCaster(const TriangleMesh& mesh) : impl_(std::make_unique<Impl>()) {
  mesh.check_consistent();
  // threads=1: deterministic, scheduling-independent BVH builds (see the class comment).
  impl_->device = rtcNewDevice("threads=1");
  if (!impl_->device)
    throw Error("Embree: cannot create a device (error " + std::to_string(rtcGetDeviceError(nullptr)) + ")");
  rtcSetDeviceErrorFunction(impl_->device, on_embree_error, &impl_->errors);
  impl_->scene = rtcNewScene(impl_->device);
  rtcSetSceneBuildQuality(impl_->scene, RTC_BUILD_QUALITY_HIGH);
  if (!mesh.triangles.empty()) {
    RTCGeometry geom = rtcNewGeometry(impl_->device, RTC_GEOMETRY_TYPE_TRIANGLE);
    fill_vertices(geom, mesh, 0);
    fill_indices(geom, mesh);
    rtcCommitGeometry(geom);
    rtcAttachGeometry(impl_->scene, geom);
    rtcReleaseGeometry(geom);
  }
  rtcCommitScene(impl_->scene);
  impl_->check("building the static scene");
  impl_->materials = mesh.materials;
  impl_->albedo = mesh.albedo_scale;
}

RayCaster::~RayCaster() = default;

std::size_t RayCaster::num_static_triangles() const { return impl_->materials.size(); }

std::unique_ptr<DynamicScene> RayCaster::build_dynamic(const TriangleMesh& start, const TriangleMesh& end) const {
  start.check_consistent();
  if (start.vertices.size() != end.vertices.size() || start.triangles.size() != end.triangles.size())
    throw Error("build_dynamic: the start and end meshes differ in topology (" + std::to_string(start.vertices.size()) +
                " vs " + std::to_string(end.vertices.size()) + " vertices)");
  std::unique_ptr<DynamicScene> d(new DynamicScene());
  d->impl_->scene = rtcNewScene(impl_->device);
  rtcSetSceneBuildQuality(d->impl_->scene, RTC_BUILD_QUALITY_LOW);
  if (!start.triangles.empty()) {
    RTCGeometry geom = rtcNewGeometry(impl_->device, RTC_GEOMETRY_TYPE_TRIANGLE);
    rtcSetGeometryTimeStepCount(geom, 2);
    fill_vertices(geom, start, 0);
    fill_vertices(geom, end, 1);
    fill_indices(geom, start);
    rtcCommitGeometry(geom);
    rtcAttachGeometry(d->impl_->scene, geom);
    rtcReleaseGeometry(geom);
  }
  rtcCommitScene(d->impl_->scene);
  impl_->check("building a dynamic scene");
  d->impl_->materials = start.materials;
  d->impl_->albedo = start.albedo_scale;
  return d;
}

void RayCaster::intersect(const std::vector<Ray>& rays, std::vector<Hit>& hits, const DynamicScene* dynamic) const {
  hits.assign(rays.size(), Hit{});
  constexpr std::size_t kChunk = 256;
  RTCRayHit rh[kChunk];
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  // Rays of one sweep come in beam-column order from one origin: coherent streams.
  ctx.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
  auto fill_hit = [](const RTCRayHit& r, const std::vector<Material>& mats, const std::vector<float>& albedo,
                     bool is_dynamic, Hit& h) {
    h.distance_m = r.ray.tfar;
    Eigen::Vector3f n(r.hit.Ng_x, r.hit.Ng_y, r.hit.Ng_z);
    const float len = n.norm();
    n = len > 0 ? Eigen::Vector3f(n / len) : Eigen::Vector3f::UnitZ();
    if (n.dot(Eigen::Vector3f(r.ray.dir_x, r.ray.dir_y, r.ray.dir_z)) > 0) n = -n;
    h.normal = n;
    h.material = mats[r.hit.primID];
    h.albedo_scale = albedo[r.hit.primID];
    h.dynamic = is_dynamic;
  };
  for (std::size_t begin = 0; begin < rays.size(); begin += kChunk) {
    const std::size_t m = std::min(kChunk, rays.size() - begin);
    for (std::size_t k = 0; k < m; ++k) {
      const Ray& in = rays[begin + k];
      RTCRayHit& r = rh[k];
      r.ray.org_x = in.origin.x();
      r.ray.org_y = in.origin.y();
      r.ray.org_z = in.origin.z();
      r.ray.dir_x = in.direction.x();
      r.ray.dir_y = in.direction.y();
      r.ray.dir_z = in.direction.z();
      r.ray.tnear = 0.0f;
      r.ray.tfar = in.tfar_m;
      r.ray.time = in.time;
      r.ray.mask = 0xFFFFFFFFu;
      r.ray.id = static_cast<unsigned>(k);
      r.ray.flags = 0;
      r.hit.geomID = RTC_INVALID_GEOMETRY_ID;
      r.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
    }
    rtcIntersect1M(impl_->scene, &ctx, rh, static_cast<unsigned>(m), sizeof(RTCRayHit));
    for (std::size_t k = 0; k < m; ++k)
      if (rh[k].hit.geomID != RTC_INVALID_GEOMETRY_ID)
        fill_hit(rh[k], impl_->materials, impl_->albedo, false, hits[begin + k]);
    if (dynamic && !dynamic->impl_->materials.empty()) {
      // tfar now holds the static hit distance: only closer moving objects can win.
      for (std::size_t k = 0; k < m; ++k) rh[k].hit.geomID = RTC_INVALID_GEOMETRY_ID;
      rtcIntersect1M(dynamic->impl_->scene, &ctx, rh, static_cast<unsigned>(m), sizeof(RTCRayHit));
      for (std::size_t k = 0; k < m; ++k)
        if (rh[k].hit.geomID != RTC_INVALID_GEOMETRY_ID)
          fill_hit(rh[k], dynamic->impl_->materials, dynamic->impl_->albedo, true, hits[begin + k]);
    }
  }
}

}  // namespace hdmnet::sim
