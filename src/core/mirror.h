/* pfsph core -- mirror images across symmetry planes (docs/theory.md §6).
 *
 * A plane is normal to axis k at coordinate c.  The image of a particle across it has the
 * reflected reference position X' = T X + o (T = diag(+-1), o = 2c on the reflected axis) and a
 * state that is a fixed linear map of its owner's:
 *   symmetric      v' = R v,   P' = R P T      (normal component reflected; R = T)
 *   skew           v' = -R v,  P' = -R P T     (tangential components reflected)
 * (an "antisymmetric" point reflection v' = -v, P' = -P T was removed: its P' is not the stress
 * of the image's deformation for either material, docs/theory.md (43))
 * written with the state sign vector S (v'_a = S_a v_a, P'_ab = S_a P_ab T_b) and the sign of
 * the image's hydrostatic pressure.  Up to two planes per axis; an image code is
 * sum_k choice_k 3^k with choice 0 = not reflected on axis k, 1/2 = across its first/second
 * plane (by coordinate), so images of images across planes of different axes exist too. */
#ifndef PFSPH_CORE_MIRROR_H
#define PFSPH_CORE_MIRROR_H

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

namespace pfsph {

enum PlaneType { SYMMETRIC = 0, SKEW = 1 };
constexpr const char *kPlaneTypeNames[] = {"symmetric", "skew"};

struct Plane {
  int axis;        // 0, 1, 2
  double coord;    // position along the axis
  int type;        // PlaneType
};

class MirrorImages {
 public:
  static constexpr int kCodes = 27;

  // the image tables of a set of planes; throws std::invalid_argument for more than two planes
  // on one axis or two at the same position
  explicit MirrorImages(std::vector<Plane> planes = {}) : planes_(std::move(planes))
  {
    std::sort(planes_.begin(), planes_.end(),
              [](const Plane &a, const Plane &b) { return a.axis != b.axis ? a.axis < b.axis : a.coord < b.coord; });
    std::vector<int> on_axis[3];
    for (int p = 0; p < (int) planes_.size(); p++) on_axis[planes_[p].axis].push_back(p);
    for (int k = 0; k < 3; k++) {
      if (on_axis[k].size() > 2)
        throw std::invalid_argument("at most two planes per axis, got " + std::to_string(on_axis[k].size()) +
                                    " on axis " + "xyz"[k]);
      if (on_axis[k].size() == 2 && planes_[on_axis[k][0]].coord == planes_[on_axis[k][1]].coord)
        throw std::invalid_argument(std::string("two planes at the same position on axis ") + "xyz"[k]);
    }
    for (int code = 0; code < kCodes; code++) fill(code, on_axis);
  }

  const std::vector<Plane> &planes() const { return planes_; }
  bool any() const { return !planes_.empty(); }
  bool valid(int code) const { return valid_[code]; }
  // S: sign of component a of the image's velocity (and rows of its stress)
  const double *sign(int code) const { return sign_[code]; }
  // T: reflection of the reference position (and columns of the stress)
  const double *geom(int code) const { return geom_[code]; }
  const double *offset(int code) const { return off_[code]; }
  double pressure_sign(int code) const { return psign_[code]; }

  // the codes a dim-D model uses: valid, and reflecting no axis beyond the model (0 first)
  std::vector<int> codes(int D) const
  {
    std::vector<int> out;
    for (int c = 0; c < kCodes; c++) {
      if (!valid_[c]) continue;
      int cc = c, ok = 1;
      for (int k = 0; k < 3; k++, cc /= 3)
        if (cc % 3 && k >= D) ok = 0;
      if (ok) out.push_back(c);
    }
    return out;
  }

  // the reference position X' = T x + o of the image 'code' of a particle at x
  template <int D> Eigen::Matrix<double, D, 1> position(const double *x, int code) const
  {
    Eigen::Matrix<double, D, 1> X;
    for (int a = 0; a < D; a++) X[a] = geom_[code][a] * x[a] + off_[code][a];
    return X;
  }

  // true when the particle at x lies on a plane that 'code' reflects it across: the image is
  // then the particle itself (or the image of a code without that reflection)
  template <int D> bool on_reflected_plane(const double *x, int code, double tol) const
  {
    for (int a = 0; a < D; a++)
      if (geom_[code][a] < 0.0 && std::fabs(geom_[code][a] * x[a] + off_[code][a] - x[a]) < tol) return true;
    return false;
  }

  // the share of a particle at x in the energy sums of the modelled part: 1/2 for each plane it
  // lies on, whose image of it is itself (a particle shared by the part and its image), so that
  // the part's energies and works are those of the whole body over its number of images
  template <int D> double energy_share(const double *x, double tol) const
  {
    double s = 1.0;
    for (const Plane &p : planes_)
      if (p.axis < D && std::fabs(x[p.axis] - p.coord) < tol) s *= 0.5;
    return s;
  }

 private:
  std::vector<Plane> planes_;
  double sign_[kCodes][3];
  double geom_[kCodes][3];
  double off_[kCodes][3];
  double psign_[kCodes];
  int valid_[kCodes];

  void fill(int code, const std::vector<int> *on_axis)
  {
    valid_[code] = 1;
    psign_[code] = 1.0;
    for (int k = 0; k < 3; k++) {
      sign_[code][k] = 1.0;
      geom_[code][k] = 1.0;
      off_[code][k] = 0.0;
    }
    int c = code;
    for (int k = 0; k < 3; k++) {
      const int choice = c % 3;
      c /= 3;
      if (choice == 0) continue;
      if (choice > (int) on_axis[k].size()) {
        valid_[code] = 0;
        continue;
      }
      const Plane &pl = planes_[on_axis[k][choice - 1]];
      geom_[code][k] = -1.0;
      off_[code][k] = 2.0 * pl.coord;
      // the image's hydrostatic pressure: antisymmetric across a skew plane
      if (pl.type == SKEW) psign_[code] = -psign_[code];
      for (int a = 0; a < 3; a++) {
        double s;
        if (pl.type == SYMMETRIC) s = (a == k) ? -1.0 : 1.0;
        else s = (a == k) ? 1.0 : -1.0;
        sign_[code][a] *= s;
      }
    }
  }
};

}    // namespace pfsph
#endif
