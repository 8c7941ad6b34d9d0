#pragma once
// Helpers shared by the physics tests: integrate the bare model (no soil surrogate, no studies
// layer) with a chosen integrator and keep every sample of the state.

#include <array>
#include <vector>

#include "ntsu/errors.hpp"
#include "ntsu/field_data/cards.hpp"
#include "ntsu/model/row_unit.hpp"
#include "ntsu/solvers/driver.hpp"

namespace ntsu::test {

struct Trajectory {
  std::vector<double> t;
  std::vector<std::array<double, model::kStateSize>> y;
  struct Event {
    double t;
    std::size_t index;
    int direction;
  };
  std::vector<Event> events;
};

/// Integrates `unit` over `soil` from y0, sampling every `dt`; latches v0 at contact onsets.
inline Trajectory integrate(const model::RowUnit& unit, const model::SoilEnvironment& soil,
                            const std::array<double, model::kStateSize>& y0, double t_end,
                            double dt, const char* integrator = "cvode", double rtol = 1e-11) {
  struct Observer final : solvers::IntegrationObserver {
    const model::RowUnit& m;
    const model::SoilEnvironment& s;
    model::ContactLatch& latch;
    Trajectory& out;
    Observer(const model::RowUnit& m_, const model::SoilEnvironment& s_, model::ContactLatch& l,
             Trajectory& o)
        : m(m_), s(s_), latch(l), out(o) {}
    void on_sample(double t, std::span<const double> y) override {
      out.t.push_back(t);
      std::array<double, model::kStateSize> a{};
      std::copy(y.begin(), y.end(), a.begin());
      out.y.push_back(a);
    }
    bool on_root(double t, std::span<double> y, std::span<const int> dirs) override {
      for (std::size_t i = 0; i < dirs.size(); ++i) {
        if (dirs[i] == 0) continue;
        out.events.push_back({t, i, dirs[i]});
        if (dirs[i] < 0) {
          const auto kind = model::event_specs()[i].kind;
          model::latch_onset(latch, kind, model::approach_velocity(m, s, kind, t, y));
        }
      }
      return true;
    }
  };
  Trajectory traj;
  model::ContactLatch latch;
  solvers::OdeSystem sys;
  sys.dimension = model::kStateSize;
  sys.root_count = model::kEventCount;
  sys.rhs = [&](double t, std::span<const double> y, std::span<double> f) {
    model::derivatives(unit, soil, latch, t, y, f);
  };
  sys.roots = [&](double t, std::span<const double> y, std::span<double> g) {
    model::event_functions(unit, soil, t, y, g);
  };
  solvers::IntegratorSettings st;
  st.relative_tolerance = rtol;
  st.absolute_tolerance = {rtol * 1e-2};
  st.max_step_s = 1e-3;
  auto integ = solvers::make_integrator(integrator, sys, st);
  Observer obs(unit, soil, latch, traj);
  solvers::drive(*integ, 0.0, y0, t_end, dt, obs);
  return traj;
}

/// The reference unit with the press wheel off and everything but gravity and springs switched
/// off: the base of the analytic-limit tests.
inline model::UnitParams bare_unit() {
  model::UnitParams u = field_data::builtin_unit();
  u.press_wheel.enabled = false;
  return u;
}

inline model::ModelSwitches conservative() {
  model::ModelSwitches s;
  s.soil = false;
  s.contact = false;
  s.damping = false;
  return s;
}

}  // namespace ntsu::test
