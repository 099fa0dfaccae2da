// Generator of the paper-style Maskle "paper7" (maskles/paper.glb): the low-resolution mask of
// Evans et al. 2009, section 3.1 (90 vertices, 82 triangle/quad faces, symmetric, covering the
// lips and the brows), flat at z = 0.17 in front of the MakeHuman neutral bench face, with a
// 'tongue' wedge into the mouth slit (3.2.1) and pre-weighted for the seven-bone rig of the
// paper's evaluation (section 4) plus its root "rest". See docs/maskle-format.md.
//
//   build/maskle-make-paper maskles/paper.glb
//
// Everything is built from constants in a fixed order: the output is the same bytes every run.
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string>
#include <vector>

#include <glm/geometric.hpp>
#include <glm/vec3.hpp>

#include "maskle/error.h"
#include "maskle/gltf_io.h"
#include "maskle/markers.h"
#include "maskle/maskle_asset.h"

namespace {

using maskle::Maskle;

// Joint columns, in the order of the rig (joint 0 = root).
enum Joint : int { rest = 0, upper_lip, lower_lip, corner_L, corner_R, brow_L, brow_R, jaw, joint_count };
const std::array<const char*, joint_count> kJointNames = {"rest",           "upper_lip", "lower_lip", "mouth_corner_L",
                                                          "mouth_corner_R", "brow_L",    "brow_R",    "jaw"};

// The gold joint positions of the MakeHuman neutral face (metres), in joint order.
const std::array<glm::vec3, joint_count> kJointPositions = {{
    {0.0f, 0.6975f, 0.0161f},      // rest
    {0.0f, 0.675f, 0.1563f},       // upper_lip
    {0.0f, 0.6458f, 0.1503f},      // lower_lip
    {0.03f, 0.6634f, 0.1408f},     // mouth_corner_L
    {-0.03f, 0.6634f, 0.1408f},    // mouth_corner_R
    {0.0337f, 0.7502f, 0.1423f},   // brow_L
    {-0.0337f, 0.7502f, 0.1423f},  // brow_R
    {0.0f, 0.6885f, 0.0641f},      // jaw
}};

// The plane of the mask, in front of the face (its nose tip is at z = 0.168).
constexpr float kFront = 0.17f;

// Weights of one vertex, written for the character's left side (x >= 0) and mirrored for x < 0.
using Weights = std::array<float, joint_count>;

// A weight row from (joint, amount) pairs; the remainder up to 1 goes to "rest".
Weights row(std::initializer_list<std::pair<Joint, float>> parts) {
  Weights w{};
  float sum = 0.0f;
  for (const auto& p : parts) {
    w[p.first] += p.second;
    sum += p.second;
  }
  w[rest] += 1.0f - sum;
  return w;
}

// Left/right mirror of a weight row.
Weights mirrored(Weights w) {
  std::swap(w[corner_L], w[corner_R]);
  std::swap(w[brow_L], w[brow_R]);
  return w;
}

struct Builder {
  Maskle m;
  std::vector<Weights> w;

  // Adds a vertex of the left half (x >= 0) with its weights; x < 0 gets the mirrored weights.
  uint32_t vertex(float x, float y, float z, const Weights& weights) {
    m.positions.push_back({x, y, z});
    w.push_back(x < 0.0f ? mirrored(weights) : weights);
    return uint32_t(m.positions.size() - 1);
  }

  // Adds a polygon, turned so that its normal points along `facing` (the mask's front side).
  void face(std::vector<uint32_t> f, const glm::vec3& facing) {
    glm::vec3 n(0.0f);  // Newell normal
    for (size_t i = 0; i < f.size(); ++i) {
      const glm::vec3& a = m.positions[f[i]];
      const glm::vec3& b = m.positions[f[(i + 1) % f.size()]];
      n += glm::vec3((a.y - b.y) * (a.z + b.z), (a.z - b.z) * (a.x + b.x), (a.x - b.x) * (a.y + b.y));
    }
    if (glm::dot(n, facing) < 0.0f) {
      // Reverse, keeping the first corner first.
      std::vector<uint32_t> r = {f[0]};
      for (size_t i = f.size() - 1; i > 0; --i) r.push_back(f[i]);
      f = r;
    }
    m.faces.push_back(f);
  }
  void quad(uint32_t a, uint32_t b, uint32_t c, uint32_t d, const glm::vec3& facing) { face({a, b, c, d}, facing); }
  void tri(uint32_t a, uint32_t b, uint32_t c, const glm::vec3& facing) { face({a, b, c}, facing); }
};

Maskle build() {
  Builder B;
  const glm::vec3 forward(0, 0, 1), down(0, -1, 0), up(0, 1, 0);

  // ---- the mouth sheet -----------------------------------------------------------------------
  // Nine columns, symmetric: the midline, half-way to the corner, the mouth corner (x = 0.0244,
  // the markers'), and two columns on the cheek up to 2.4 cm past the corners.
  const std::array<float, 9> X = {-0.048f, -0.036f, -0.0244f, -0.0122f, 0.0f, 0.0122f, 0.0244f, 0.036f, 0.048f};
  auto side = [](int c) { return c < 4 ? 8 - c : c; };  // column -> its left-side column (4..8)

  // Row weights by left-side column 4 (midline) .. 8 (outer cheek). The MakeHuman gold: upper lip
  // from the slit to ~1.5 cm above it, lower lip from the slit to ~1.5 cm below, the jaw below that,
  // the corners around x = +-2.4 cm spreading over the cheeks, rest at the border.
  const std::array<std::array<Weights, 5>, 6> kRowWeights = {{
      // r0: chin top, y = 0.625 (jaw)
      {row({{jaw, 0.80f}, {lower_lip, 0.05f}}), row({{jaw, 0.80f}, {lower_lip, 0.05f}, {corner_L, 0.03f}}),
       row({{jaw, 0.78f}, {lower_lip, 0.03f}, {corner_L, 0.07f}}), row({{jaw, 0.80f}, {corner_L, 0.05f}}),
       row({{jaw, 0.70f}, {corner_L, 0.03f}})},
      // r1: lower_lip_bottom, y = 0.6489
      {row({{lower_lip, 0.80f}, {jaw, 0.05f}, {corner_L, 0.05f}, {corner_R, 0.05f}}),
       row({{lower_lip, 0.65f}, {jaw, 0.10f}, {corner_L, 0.15f}, {corner_R, 0.02f}}),
       row({{lower_lip, 0.42f}, {jaw, 0.12f}, {corner_L, 0.32f}}),
       row({{lower_lip, 0.28f}, {jaw, 0.18f}, {corner_L, 0.38f}}),
       row({{lower_lip, 0.08f}, {jaw, 0.35f}, {corner_L, 0.25f}})},
      // lower lip line, y = 0.6601 (the slit's lower edge; the corner and the cheek columns are
      // shared with the upper line)
      {row({{lower_lip, 0.90f}, {corner_L, 0.05f}, {corner_R, 0.05f}}),
       row({{lower_lip, 0.72f}, {corner_L, 0.20f}, {corner_R, 0.03f}}),
       row({{corner_L, 0.50f}, {upper_lip, 0.20f}, {lower_lip, 0.22f}, {jaw, 0.03f}}),
       row({{corner_L, 0.44f}, {upper_lip, 0.10f}, {lower_lip, 0.20f}, {jaw, 0.06f}}),
       row({{corner_L, 0.25f}, {lower_lip, 0.08f}, {jaw, 0.18f}})},
      // upper lip line, y = 0.6608 (the slit's upper edge)
      {row({{upper_lip, 1.0f}}), row({{upper_lip, 0.80f}, {corner_L, 0.18f}}), Weights{}, Weights{}, Weights{}},
      // r4: upper_lip_top, y = 0.6696
      {row({{upper_lip, 1.0f}}), row({{upper_lip, 0.88f}, {corner_L, 0.10f}}),
       row({{upper_lip, 0.50f}, {corner_L, 0.30f}, {lower_lip, 0.03f}}),
       row({{upper_lip, 0.12f}, {lower_lip, 0.08f}, {corner_L, 0.35f}}),
       row({{lower_lip, 0.03f}, {corner_L, 0.22f}, {jaw, 0.08f}})},
      // r5: y = 0.680 (the upper lip fades out below the nose)
      {row({{upper_lip, 0.30f}}), row({{upper_lip, 0.35f}, {corner_L, 0.03f}}),
       row({{upper_lip, 0.25f}, {corner_L, 0.18f}}), row({{upper_lip, 0.07f}, {corner_L, 0.16f}}),
       row({{corner_L, 0.10f}})},
  }};
  // r6: the nose base, y = 0.690: the border, rest only.

  const std::array<float, 7> rowY = {0.625f, 0.6489f, 0.6601f, 0.6608f, 0.6696f, 0.680f, 0.690f};
  // The lip line's y per column: the corners and the cheek at the corners' height, the slit's two
  // edges at the midline landmarks and, half-way, 1 mm apart.
  auto lip_y = [&](int c, bool upper) {
    const int s = side(c);
    if (s >= 6) return 0.661f;
    if (s == 4) return upper ? 0.6608f : 0.6601f;
    return upper ? 0.6609f : 0.6600f;
  };

  std::array<std::array<uint32_t, 9>, 7> G{};  // G[row][column]
  for (int r = 0; r < 7; ++r) {
    for (int c = 0; c < 9; ++c) {
      const int s = side(c) - 4;
      if (r == 3 && s >= 2) {  // the upper lip line shares the corners and the cheek with the lower
        G[r][c] = G[2][c];
        continue;
      }
      const float y = (r == 2 || r == 3) ? lip_y(c, r == 3) : rowY[r];
      const Weights wt = r == 6 ? row({}) : kRowWeights[r][s];
      G[r][c] = B.vertex(X[c], y, kFront, wt);
    }
  }
  const uint32_t cornerL = G[2][6], cornerR = G[2][2];
  // Quads between consecutive rows (the slit between rows 2 and 3 stays open); the quads that
  // touch a mouth corner from the cheek side or the lip side are split into triangles fanning
  // from the corner, so the corner can bend.
  for (int r = 0; r < 6; ++r) {
    if (r == 2) continue;  // the slit
    for (int c = 0; c < 8; ++c) {
      const uint32_t a = G[r][c], b = G[r][c + 1], d = G[r + 1][c], e = G[r + 1][c + 1];
      const bool at_corner = (r == 1 || r == 3) && (c == 1 || c == 2 || c == 5 || c == 6);
      if (!at_corner) {
        B.quad(a, b, e, d, forward);
        continue;
      }
      // Split along the diagonal through the corner vertex.
      const uint32_t corner = (c <= 2) ? cornerR : cornerL;
      if (corner == b || corner == d) {
        B.tri(b, e, d, forward);
        B.tri(a, b, d, forward);
      } else {
        B.tri(a, b, e, forward);
        B.tri(a, e, d, forward);
      }
    }
  }

  // ---- the tongue ----------------------------------------------------------------------------
  // A thin wedge from the slit's edges backward into the mouth: the upper sheet starts at the
  // upper lip line, the lower sheet at the lower lip line, both meet at the tip 2.5 cm behind the
  // front plane. The mask's front side continues over the fold, so the upper sheet faces down and
  // the lower sheet faces up (the face's lips lie on the mask's back side, as everywhere else).
  const float zMid = kFront - 0.0125f, zTip = kFront - 0.025f;
  const std::array<float, 3> TX = {-0.0122f, 0.0f, 0.0122f};
  std::array<uint32_t, 3> MU{}, ML{}, T{};
  for (int k = 0; k < 3; ++k) {
    const bool mid = k == 1;
    const float yu = mid ? 0.66065f : 0.66070f;
    MU[k] = B.vertex(TX[k], yu, zMid, mid ? row({{upper_lip, 1.0f}}) : row({{upper_lip, 0.85f}, {corner_L, 0.12f}}));
  }
  for (int k = 0; k < 3; ++k) {
    const bool mid = k == 1;
    const float yl = mid ? 0.66030f : 0.66025f;
    ML[k] = B.vertex(TX[k], yl, zMid, mid ? row({{lower_lip, 0.95f}}) : row({{lower_lip, 0.80f}, {corner_L, 0.15f}}));
  }
  for (int k = 0; k < 3; ++k)
    T[k] = B.vertex(TX[k], 0.66048f, zTip,
                    k == 1 ? row({{upper_lip, 0.5f}, {lower_lip, 0.5f}})
                           : row({{upper_lip, 0.42f}, {lower_lip, 0.42f}, {corner_L, 0.12f}}));
  // Front edges of the two sheets: corner R, the three slit vertices, corner L.
  const std::array<uint32_t, 5> U = {cornerR, G[3][3], G[3][4], G[3][5], cornerL};
  const std::array<uint32_t, 5> L = {cornerR, G[2][3], G[2][4], G[2][5], cornerL};
  auto sheet = [&](const std::array<uint32_t, 5>& front, const std::array<uint32_t, 3>& mid, const glm::vec3& facing) {
    B.tri(front[0], front[1], mid[0], facing);
    B.quad(front[1], front[2], mid[1], mid[0], facing);
    B.quad(front[2], front[3], mid[2], mid[1], facing);
    B.tri(front[3], front[4], mid[2], facing);
    B.tri(front[0], mid[0], T[0], facing);
    B.quad(mid[0], mid[1], T[1], T[0], facing);
    B.quad(mid[1], mid[2], T[2], T[1], facing);
    B.tri(mid[2], front[4], T[2], facing);
  };
  sheet(U, MU, down);
  sheet(L, ML, up);

  // ---- the brows -----------------------------------------------------------------------------
  // One island per side, 3 rows x 4 columns: the lower row passes through the eye corners (the
  // eye landmarks), the middle row along the brow, the top row on the forehead.
  std::array<std::array<std::array<uint32_t, 4>, 3>, 2> Bw{};  // [side][row][column]
  const std::array<float, 4> BX = {0.008f, 0.0203f, 0.0435f, 0.062f};
  const std::array<std::array<float, 4>, 3> BY = {{{0.7272f, 0.7275f, 0.7288f, 0.7300f},
                                                   {0.7520f, 0.7520f, 0.7520f, 0.7500f},
                                                   {0.7720f, 0.7720f, 0.7720f, 0.7700f}}};
  // The MakeHuman gold: the brow bone peaks (~0.55) above the inner half of the eye, fades toward
  // the eye corners, the temple and the forehead, and reaches a little across the midline.
  const std::array<std::array<Weights, 4>, 3> kBrowWeights = {{
      {row({{brow_L, 0.08f}, {brow_R, 0.02f}}), row({{brow_L, 0.04f}}), row({{brow_L, 0.02f}}), row({})},
      {row({{brow_L, 0.30f}, {brow_R, 0.08f}}), row({{brow_L, 0.60f}}), row({{brow_L, 0.40f}}), row({{brow_L, 0.12f}})},
      {row({{brow_L, 0.15f}, {brow_R, 0.05f}}), row({{brow_L, 0.28f}}), row({{brow_L, 0.18f}}), row({{brow_L, 0.04f}})},
  }};
  for (int s = 0; s < 2; ++s) {  // right (x < 0) first, then left, so the order follows +x like the mouth
    const float sign = s == 0 ? -1.0f : 1.0f;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 4; ++c) {
        const int cc = s == 0 ? 3 - c : c;  // right side listed from the outside in
        Bw[s][r][cc] = B.vertex(sign * BX[cc], BY[r][cc], kFront, kBrowWeights[r][cc]);
      }
  }
  for (int s = 0; s < 2; ++s) {
    for (int c = 0; c < 3; ++c) {
      // Lower band: triangles, the diagonals through the eye-corner landmarks (columns 1 and 2).
      const uint32_t a = Bw[s][0][c], b = Bw[s][0][c + 1], d = Bw[s][1][c], e = Bw[s][1][c + 1];
      if (c == 0) {
        B.tri(a, b, d, forward);
        B.tri(b, e, d, forward);
      } else {
        B.tri(a, b, e, forward);
        B.tri(a, e, d, forward);
      }
      B.quad(Bw[s][1][c], Bw[s][1][c + 1], Bw[s][2][c + 1], Bw[s][2][c], forward);
    }
  }

  // ---- the asset -----------------------------------------------------------------------------
  Maskle& m = B.m;
  m.name = "paper7";
  m.triangles = maskle::triangulate_faces(m.faces);
  for (int j = 0; j < joint_count; ++j) {
    m.joint_names.push_back(kJointNames[j]);
    // The lower lip hangs under the jaw (as in the MakeHuman and Second Life rigs): opening the jaw
    // carries it; every other joint is a child of the root.
    m.joint_parents.push_back(j == rest ? -1 : j == lower_lip ? int(jaw) : int(rest));
  }
  for (const Weights& wt : B.w)
    for (float x : wt) m.weights.push_back(x);
  using namespace maskle;
  m.landmarks[mouth_corner_left] = cornerL;
  m.landmarks[mouth_corner_right] = cornerR;
  m.landmarks[upper_lip_top] = G[4][4];
  m.landmarks[upper_lip_bottom] = G[3][4];
  m.landmarks[lower_lip_top] = G[2][4];
  m.landmarks[lower_lip_bottom] = G[1][4];
  m.landmarks[eye_left_inner] = Bw[1][0][1];
  m.landmarks[eye_left_outer] = Bw[1][0][2];
  m.landmarks[eye_right_inner] = Bw[0][0][1];
  m.landmarks[eye_right_outer] = Bw[0][0][2];
  for (int k = 0; k < 3; ++k) m.tongue.push_back(MU[k]);
  for (int k = 0; k < 3; ++k) m.tongue.push_back(ML[k]);
  for (int k = 0; k < 3; ++k) m.tongue.push_back(T[k]);

  MarkerPoints lp{};
  for (int k = 0; k < marker_count; ++k) lp[k] = m.positions[m.landmarks[k]];
  const float size = face_frame(lp).size;
  for (int j = 0; j < joint_count; ++j)
    m.anchors.push_back(make_anchor(kJointPositions[j], m.positions, m.triangles, size));
  return m;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: %s OUTPUT.glb\n  writes the paper-style Maskle \"paper7\"\n", argv[0]);
    return 1;
  }
  try {
    const maskle::Maskle m = build();
    maskle::validate_maskle(m, "paper7");
    maskle::write_maskle(m, argv[1]);
    std::printf("%s: %u vertices, %zu faces (%zu triangles), %u joints\n", argv[1], m.vertex_count(), m.faces.size(),
                m.triangles.size(), m.joint_count());
  } catch (const maskle::Error& e) {
    std::fprintf(stderr, "maskle-make-paper: %s\n", e.message().c_str());
    return static_cast<int>(e.code());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "maskle-make-paper: %s\n", e.what());
    return 1;
  }
  return 0;
}
