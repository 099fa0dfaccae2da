// io_floor: the I/O floor of `maskle fit`: the same library reads the face with
// maskle::load_face (the fit's load: parse, accessors, world-space geometry, normals) and writes
// it back unchanged with maskle::write_unchanged (the fit's writer: buffer merge, serialisation,
// atomic rename), nothing in between.
//
//   maskle_io_floor -i face.glb -o out.glb [--repeat N]
//
// Prints one JSON line: {"vertices":..,"load_s":..,"write_s":..,"total_s":..} (the best of N runs
// when --repeat is given; the whole process is what perf.sh times).
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string>

#include "maskle/gltf_io.h"

int main(int argc, char** argv) {
  std::string input, output;
  int repeat = 1;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "-i" && i + 1 < argc)
      input = argv[++i];
    else if (a == "-o" && i + 1 < argc)
      output = argv[++i];
    else if (a == "--repeat" && i + 1 < argc)
      repeat = std::atoi(argv[++i]);
    else {
      std::fprintf(stderr, "usage: maskle_io_floor -i face.glb -o out.glb [--repeat N]\n");
      return 1;
    }
  }
  if (input.empty() || output.empty()) {
    std::fprintf(stderr, "usage: maskle_io_floor -i face.glb -o out.glb [--repeat N]\n");
    return 1;
  }
  using Clock = std::chrono::steady_clock;
  auto secs = [](Clock::time_point a, Clock::time_point b) { return std::chrono::duration<double>(b - a).count(); };
  double best_load = 1e300, best_write = 1e300, best_total = 1e300;
  size_t vertices = 0;
  try {
    for (int r = 0; r < (repeat > 0 ? repeat : 1); ++r) {
      const auto t0 = Clock::now();
      maskle::FaceScene face = maskle::load_face(input);
      const auto t1 = Clock::now();
      maskle::write_unchanged(face, output);
      const auto t2 = Clock::now();
      vertices = face.mesh.positions.size();
      if (secs(t0, t2) < best_total) best_load = secs(t0, t1), best_write = secs(t1, t2), best_total = secs(t0, t2);
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "maskle_io_floor: %s\n", e.what());
    return 2;
  }
  std::printf("{\"vertices\":%zu,\"load_s\":%.6f,\"write_s\":%.6f,\"total_s\":%.6f}\n", vertices, best_load, best_write,
              best_total);
  return 0;
}
