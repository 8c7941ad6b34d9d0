// Equations of motion assembled from body Jacobians, checked against the Lagrangian built from
// positions (energy()), by finite differences; mass-matrix limits against hand formulas.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>

#include "test_support.hpp"

using namespace ntsu;
using model::kCoordinates;
using model::kStateSize;

namespace {

Eigen::Matrix3d M_of(const model::RowUnit& u, const std::array<double, kStateSize>& y) {
  const auto m = model::mass_matrix(u, std::span<const double>(y.data(), kCoordinates));
  Eigen::Matrix3d M;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) M(i, j) = m[static_cast<std::size_t>(3 * i + j)];
  return M;
}

}  // namespace

TEST(Kinematics, MassMatrixSymmetricPositiveDefinite) {
  model::UnitParams p = field_data::builtin_unit();
  const model::RowUnit u(p, test::conservative(), 1.94);
  const std::array<double, kStateSize> y{0.05, 0.6, 0.4, 0, 0, 0};
  const Eigen::Matrix3d M = M_of(u, y);
  EXPECT_LT((M - M.transpose()).norm(), 1e-12 * M.norm());
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(M);
  EXPECT_GT(es.eigenvalues().minCoeff(), 0.0);
}

TEST(Kinematics, MassMatrixLimitsMatchHandFormulas) {
  const model::UnitParams p = test::bare_unit();
  const model::RowUnit u(p, test::conservative(), 1.94);
  const std::array<double, kStateSize> y{0.1, 0.5, 0.0, 0, 0, 0};
  const Eigen::Matrix3d M = M_of(u, y);
  const double L = p.linkage.link_length_m, L0 = p.arm.length_m;
  // Linkage: everything on the frame translates on a circle of radius L; the links rotate.
  const double m_frame_group = p.frame.mass_kg + p.arm.mass_kg + p.gauge_wheel.mass_kg;
  EXPECT_NEAR(M(0, 0), m_frame_group * L * L + p.linkage.links_mass_kg * L * L / 3.0, 1e-12);
  // Arm about O, the study's lumped J = J2 + m2 L0^2 + J1 + m1 L0^2 / 4
  const double J = p.gauge_wheel.spin_inertia_kg_m2 + p.gauge_wheel.mass_kg * L0 * L0 +
                   p.arm.centroidal_inertia_kg_m2 + p.arm.mass_kg * L0 * L0 / 4.0;
  EXPECT_NEAR(M(1, 1), J, 1e-12);
  // The frame's translation couples the arm: M_01 = (m1 L0/2 + m2 L0) L cos(theta - phi)
  const double c = (p.arm.mass_kg * L0 / 2 + p.gauge_wheel.mass_kg * L0) * L;
  EXPECT_NEAR(M(0, 1), c * std::cos(y[1] - y[0]), 1e-12);
}

TEST(Kinematics, AccelerationsSatisfyLagrangeEquationsOfTheEnergy) {
  // Conservative model: M q'' = dT/dq - dM/dt q' - dV/dq, all terms from energy() and
  // mass_matrix() by central differences; q'' from derivatives().
  model::UnitParams p = field_data::builtin_unit();
  p.spring.stiffness_N_per_m = 6000.0;
  p.spring.free_length_m = 0.30;  // compressed over the whole test state
  const model::RowUnit u(p, test::conservative(), 1.94);
  const model::NoSoil soil;
  const model::ContactLatch latch;
  const std::array<double, kStateSize> y{0.07, 0.55, 0.45, 0.8, -2.0, 1.5};
  std::array<double, kStateSize> f{};
  model::derivatives(u, soil, latch, 0.3, y, f);
  const Eigen::Vector3d qdd(f[3], f[4], f[5]);
  const Eigen::Vector3d qd(y[3], y[4], y[5]);

  const double h = 1e-6;
  Eigen::Vector3d dT, dV;
  for (std::size_t i = 0; i < 3; ++i) {
    auto yp = y, ym = y;
    yp[i] += h;
    ym[i] -= h;
    const auto ep = model::energy(u, 0.3, yp), em = model::energy(u, 0.3, ym);
    dT(static_cast<int>(i)) = (ep.kinetic_J - em.kinetic_J) / (2 * h);
    dV(static_cast<int>(i)) = (ep.potential_J - em.potential_J) / (2 * h);
  }
  auto yp = y, ym = y;
  for (std::size_t j = 0; j < 3; ++j) {
    yp[j] += h * qd(static_cast<int>(j));
    ym[j] -= h * qd(static_cast<int>(j));
  }
  const Eigen::Matrix3d Mdot = (M_of(u, yp) - M_of(u, ym)) / (2 * h);
  const Eigen::Vector3d lhs = M_of(u, y) * qdd;
  const Eigen::Vector3d rhs = dT - Mdot * qd - dV;
  EXPECT_LT((lhs - rhs).norm(), 1e-6 * rhs.norm()) << "lhs " << lhs.transpose() << " rhs "
                                                     << rhs.transpose();
}
