// Ray casting over an Embree 3 scene. This is the only translation unit that includes Embree.
// Each RayCaster owns its device and scene (no global state); the scene is committed once in the
// constructor and only queried afterwards (rtcIntersect1 on a committed scene is thread-safe).
#include "maskle/raycast.h"

#include <cmath>
#include <cstring>
#include <limits>
#include <mutex>
#include <string>

#include <embree3/rtcore.h>
#include <glm/geometric.hpp>

#include "maskle/error.h"

namespace maskle {

namespace {

const char* error_name(RTCError code) {
  switch (code) {
    case RTC_ERROR_NONE:
      return "no error";
    case RTC_ERROR_UNKNOWN:
      return "unknown error";
    case RTC_ERROR_INVALID_ARGUMENT:
      return "invalid argument";
    case RTC_ERROR_INVALID_OPERATION:
      return "invalid operation";
    case RTC_ERROR_OUT_OF_MEMORY:
      return "out of memory";
    case RTC_ERROR_UNSUPPORTED_CPU:
      return "unsupported CPU";
    case RTC_ERROR_CANCELLED:
      return "cancelled";
  }
  return "error";
}

[[noreturn]] void fail(const std::string& message) { throw Error(ExitCode::fit, "", "raycast", "Embree: " + message); }

}  // namespace

struct RayCaster::Impl {
  RTCDevice device = nullptr;
  RTCScene scene = nullptr;

  // The first error Embree reported through the device callback (may be called from any thread).
  mutable std::mutex error_mutex;
  bool has_error = false;
  std::string error_message;

  static void on_error(void* user, RTCError code, const char* str) {
    auto* self = static_cast<Impl*>(user);
    std::lock_guard<std::mutex> lock(self->error_mutex);
    if (self->has_error) return;
    self->has_error = true;
    self->error_message = error_name(code);
    if (str && *str) self->error_message += std::string(": ") + str;
  }

  // Throws if an error was recorded (the destructor of the owner releases what was made).
  void check() const {
    std::lock_guard<std::mutex> lock(error_mutex);
    if (has_error) fail(error_message);
  }

  ~Impl() {
    if (scene) rtcReleaseScene(scene);
    if (device) rtcReleaseDevice(device);
  }
};

RayCaster::RayCaster(const std::vector<glm::vec3>& positions, const std::vector<glm::uvec3>& triangles)
    : impl_(std::make_unique<Impl>()) {
  const size_t nv = positions.size();
  for (const auto& t : triangles)
    if (t.x >= nv || t.y >= nv || t.z >= nv)
      throw Error(ExitCode::fit, "", "raycast", "triangle index out of range of the positions");

  Impl& im = *impl_;
  im.device = rtcNewDevice(nullptr);
  if (!im.device) fail(std::string("device creation failed (") + error_name(rtcGetDeviceError(nullptr)) + ")");
  rtcSetDeviceErrorFunction(im.device, &Impl::on_error, &im);

  im.scene = rtcNewScene(im.device);
  im.check();
  if (!im.scene) fail("scene creation failed");
  rtcSetSceneFlags(im.scene, RTC_SCENE_FLAG_ROBUST);
  rtcSetSceneBuildQuality(im.scene, RTC_BUILD_QUALITY_HIGH);

  if (!triangles.empty() && nv > 0) {
    RTCGeometry geom = rtcNewGeometry(im.device, RTC_GEOMETRY_TYPE_TRIANGLE);
    im.check();
    if (!geom) fail("geometry creation failed");
    // Buffers allocated by Embree (padded as Embree requires) and filled with copies of the data.
    auto* vb = static_cast<float*>(
        rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float), nv));
    auto* ib = static_cast<unsigned*>(rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                                              3 * sizeof(unsigned), triangles.size()));
    if (!vb || !ib) {
      rtcReleaseGeometry(geom);
      im.check();
      fail("buffer allocation failed");
    }
    for (size_t i = 0; i < nv; ++i) {
      vb[3 * i + 0] = positions[i].x;
      vb[3 * i + 1] = positions[i].y;
      vb[3 * i + 2] = positions[i].z;
    }
    for (size_t i = 0; i < triangles.size(); ++i) {
      ib[3 * i + 0] = triangles[i].x;
      ib[3 * i + 1] = triangles[i].y;
      ib[3 * i + 2] = triangles[i].z;
    }
    rtcCommitGeometry(geom);
    rtcAttachGeometry(im.scene, geom);  // geomID 0
    rtcReleaseGeometry(geom);           // the scene holds the reference now
    im.check();
  }
  rtcCommitScene(im.scene);
  im.check();
}

RayCaster::~RayCaster() = default;

RayHit RayCaster::intersect(const glm::vec3& origin, const glm::vec3& direction, float t_near, float t_far) const {
  RayHit out;
  if (!(glm::dot(direction, direction) > 0.0f)) return out;  // zero or NaN direction
  // Embree requires 0 <= tnear <= tfar.
  if (!(t_near >= 0.0f)) t_near = 0.0f;
  if (!(t_far >= t_near)) return out;

  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  RTCRayHit rh;
  std::memset(&rh, 0, sizeof(rh));
  rh.ray.org_x = origin.x;
  rh.ray.org_y = origin.y;
  rh.ray.org_z = origin.z;
  rh.ray.dir_x = direction.x;
  rh.ray.dir_y = direction.y;
  rh.ray.dir_z = direction.z;
  rh.ray.tnear = t_near;
  rh.ray.tfar = t_far;
  rh.ray.time = 0.0f;
  rh.ray.mask = std::numeric_limits<unsigned>::max();
  rh.ray.id = 0;
  rh.ray.flags = 0;
  rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  rh.hit.primID = RTC_INVALID_GEOMETRY_ID;
  rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
  rtcIntersect1(impl_->scene, &context, &rh);

  if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return out;
  out.hit = true;
  out.triangle = rh.hit.primID;
  out.t = rh.ray.tfar;
  const float u = rh.hit.u, v = rh.hit.v;
  out.barycentric = glm::vec3(1.0f - u - v, u, v);
  return out;
}

}  // namespace maskle
