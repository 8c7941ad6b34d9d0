#include "ntsu/errors.hpp"
#include "ntsu/soil_surrogate/fft.hpp"

#include <fftw3.h>

#include <map>
#include <mutex>
#include <stdexcept>
#include <utility>

namespace ntsu::soil_surrogate {
namespace {

/// Plans made once per size and direction, under one lock (FFTW's planner is not thread-safe);
/// executing a plan on new arrays (fftw_execute_dft_*) is thread-safe.
class PlanCache {
 public:
  ~PlanCache() {
    for (auto& [key, plan] : plans_) fftw_destroy_plan(plan);
  }
  fftw_plan get(std::size_t n, bool forward) {
    std::lock_guard lock(mutex_);
    const auto key = std::pair{n, forward};
    if (auto it = plans_.find(key); it != plans_.end()) return it->second;
    std::vector<double> real(n);
    std::vector<std::complex<double>> cplx(n / 2 + 1);
    auto* c = reinterpret_cast<fftw_complex*>(cplx.data());
    const unsigned flags = FFTW_ESTIMATE | FFTW_UNALIGNED;
    const int size = static_cast<int>(n);
    fftw_plan plan = forward ? fftw_plan_dft_r2c_1d(size, real.data(), c, flags)
                             : fftw_plan_dft_c2r_1d(size, c, real.data(), flags);
    if (!plan) throw std::runtime_error("FFTW could not make a plan");
    plans_.emplace(key, plan);
    return plan;
  }

 private:
  std::mutex mutex_;
  std::map<std::pair<std::size_t, bool>, fftw_plan> plans_;
};

PlanCache& cache() {
  static PlanCache c;
  return c;
}

}  // namespace

std::vector<std::complex<double>> forward_real_fft(const std::vector<double>& x) {
  if (x.size() < 2) throw InputError("forward_real_fft: need at least 2 samples");
  std::vector<double> in(x);
  std::vector<std::complex<double>> out(x.size() / 2 + 1);
  fftw_execute_dft_r2c(cache().get(x.size(), true), in.data(),
                       reinterpret_cast<fftw_complex*>(out.data()));
  return out;
}

std::vector<double> inverse_real_fft(const std::vector<std::complex<double>>& half, std::size_t n) {
  if (half.size() != n / 2 + 1) throw InputError("inverse_real_fft: size mismatch");
  std::vector<std::complex<double>> in(half);  // c2r destroys its input
  std::vector<double> out(n);
  fftw_execute_dft_c2r(cache().get(n, false), reinterpret_cast<fftw_complex*>(in.data()),
                       out.data());
  return out;
}

}  // namespace ntsu::soil_surrogate
