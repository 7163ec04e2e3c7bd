// hmesh info FILE [--json]: what a mesh file holds, what the loader repaired,
// and its topology (components, boundary loops, Euler characteristic, genus).
#include <cstdint>
#include <cstdio>
#include <iostream>
#include <optional>
#include <vector>

#include "commands.h"
#include "common.h"
#include "hmesh/measures.h"

namespace hmesh::cli {
namespace {

// The fields of `hmesh info`: hmesh::summarize() (one fused pass on small
// meshes, the same values as the separate measures) plus Euler characteristic
// and genus. euler = V - E + F where V counts only the vertices used by some
// face (isolated vertices are points, not part of the surface, and
// connected_components() does not count them either). Each component i of an
// orientable surface has euler_i = 2 - 2 g_i - b_i, so the total genus
// sum(g_i) = (2 * components - euler - boundary_loops) / 2. It is reported
// only for a valid mesh with at least one face (a valid halfedge mesh is an
// orientable 2-manifold with boundary) and only when that value is a
// non-negative integer; otherwise it is null.
struct Summary : MeshSummary {
  std::int64_t euler = 0;
  std::optional<std::int64_t> genus;
};

Summary info_summary(const Manifold& m) {
  Summary s;
  static_cast<MeshSummary&>(s) = hmesh::summarize(m);
  s.euler = static_cast<std::int64_t>(s.used_vertices) - static_cast<std::int64_t>(s.edges) +
            static_cast<std::int64_t>(s.faces);
  const std::int64_t twice_genus = 2 * static_cast<std::int64_t>(s.components) - s.euler -
                                   static_cast<std::int64_t>(s.boundary_loops);
  if (s.valid && s.faces > 0 && twice_genus >= 0 && twice_genus % 2 == 0) s.genus = twice_genus / 2;
  return s;
}

Json vec_json(const Vec3& v) { return Json::array({v.x(), v.y(), v.z()}); }

Json to_json(const std::string& file, const Summary& s, const BuildReport& r, double load_s) {
  Json j = Json::object();
  j["file"] = file;
  j["vertices"] = s.vertices;
  j["faces"] = s.faces;
  j["edges"] = s.edges;
  j["halfedges"] = s.halfedges;
  j["boundary_loops"] = s.boundary_loops;
  j["components"] = s.components;
  j["closed"] = s.closed;
  j["valid"] = s.valid;
  j["euler"] = s.euler;
  j["genus"] = s.genus ? Json(*s.genus) : Json(nullptr);
  j["area"] = s.area;
  j["volume"] = s.volume ? Json(*s.volume) : Json(nullptr);
  j["bbox_min"] = vec_json(s.bbox_min);
  j["bbox_max"] = vec_json(s.bbox_max);
  Json degrees = Json::object();
  for (std::size_t deg = 0; deg < s.face_degrees.size(); ++deg)
    if (s.face_degrees[deg]) degrees[std::to_string(deg)] = s.face_degrees[deg];
  j["face_degrees"] = degrees;
  j["repairs"] = report_json(r);
  j["load_seconds"] = load_s;
  return j;
}

void print_text(const std::string& file, const Summary& s, const BuildReport& r, double load_s) {
  auto yes = [](bool b) { return b ? "yes" : "no"; };
  std::printf("file            %s\n", file.c_str());
  std::printf("vertices        %zu\n", s.vertices);
  std::printf("faces           %zu\n", s.faces);
  std::printf("edges           %zu\n", s.edges);
  std::printf("halfedges       %zu\n", s.halfedges);
  std::printf("components      %zu\n", s.components);
  std::printf("boundary loops  %zu\n", s.boundary_loops);
  std::printf("closed          %s\n", yes(s.closed));
  std::printf("valid           %s\n", yes(s.valid));
  std::printf("euler           %lld\n", static_cast<long long>(s.euler));
  if (s.genus)
    std::printf("genus           %lld\n", static_cast<long long>(*s.genus));
  else
    std::printf("genus           n/a\n");
  std::printf("area            %.9g\n", s.area);
  if (s.volume)
    std::printf("volume          %.9g\n", *s.volume);
  else
    std::printf("volume          n/a (not closed)\n");
  std::printf("bbox min        %.9g %.9g %.9g\n", s.bbox_min.x(), s.bbox_min.y(), s.bbox_min.z());
  std::printf("bbox max        %.9g %.9g %.9g\n", s.bbox_max.x(), s.bbox_max.y(), s.bbox_max.z());
  std::printf("face degrees   ");
  bool any_face = false;
  for (std::size_t deg = 0; deg < s.face_degrees.size(); ++deg)
    if (s.face_degrees[deg]) {
      std::printf(" %zu:%zu", deg, s.face_degrees[deg]);
      any_face = true;
    }
  if (!any_face) std::printf(" none");
  std::printf("\n");
  std::printf("repairs         %s\n", r.summary().c_str());
  for (const std::string& msg : r.messages) std::printf("                - %s\n", msg.c_str());
  std::printf("load time       %.3f s\n", load_s);
}

}  // namespace

Json info_json(const std::string& file, const Manifold& m, const BuildReport& report,
               double load_seconds) {
  return to_json(file, info_summary(m), report, load_seconds);
}

int run_info(const InfoOptions& o) {
  BuildReport report;
  Stopwatch clock;
  const Manifold m = load_input(o.file, &report);
  const double load_s = clock.seconds();
  const Summary s = info_summary(m);
  if (o.json)
    std::cout << to_json(o.file, s, report, load_s).dump() << '\n';
  else
    print_text(o.file, s, report, load_s);
  std::cout.flush();
  return kExitOk;
}

}  // namespace hmesh::cli
