// Cost of the covariance update (docs/benchmarks.md, "Numerics"): EkfUpdate (the Joseph form in
// its any-gain expansion) against the former P - W Wᵀ (W = P Hᵀ L⁻ᵀ), on a covariance of the
// default MSCKF's size (15 + 6 · 12 clones = 87) and m rows (a GPS fix: 3; a keyframe's stacked,
// QR-compressed visual update: up to 87).
#include <Eigen/Cholesky>
#include <benchmark/benchmark.h>

#include "vigil/core/random.h"
#include "vigil/estimator/update.h"

namespace vigil {
namespace {

constexpr int kStates = 87;

struct Problem {
  Eigen::MatrixXd P, H, R;
  Eigen::VectorXd r;
};

Problem MakeProblem(int m) {
  Rng rng(7);
  Problem p;
  Eigen::MatrixXd L(kStates, kStates);
  for (int i = 0; i < L.size(); ++i) L.data()[i] = rng.Normal();
  p.P = L * L.transpose() / kStates + Eigen::MatrixXd::Identity(kStates, kStates);
  p.H.resize(m, kStates);
  for (int i = 0; i < p.H.size(); ++i) p.H.data()[i] = rng.Normal();
  p.R = 0.5 * Eigen::MatrixXd::Identity(m, m);
  p.r = Eigen::VectorXd::Constant(m, 0.01);
  return p;
}

void BM_JosephExpanded(benchmark::State& state) {
  const Problem p = MakeProblem(static_cast<int>(state.range(0)));
  Eigen::MatrixXd P = p.P;
  for (auto _ : state) {
    P = p.P;
    const UpdateSolution sol = EkfUpdate(P, p.H, p.r, p.R, 1e300, 0, MeasurementKind::kCamera);
    benchmark::DoNotOptimize(sol.dx.data());
    benchmark::DoNotOptimize(P.data());
  }
}
BENCHMARK(BM_JosephExpanded)->Arg(3)->Arg(30)->Arg(87);

// The former evaluation (update.cc before the change), kept here as the reference of the cost.
void BM_FormerPMinusWWt(benchmark::State& state) {
  const Problem p = MakeProblem(static_cast<int>(state.range(0)));
  Eigen::MatrixXd P = p.P;
  for (auto _ : state) {
    P = p.P;
    const Eigen::MatrixXd PHt = P * p.H.transpose();
    Eigen::MatrixXd S = p.H * PHt + p.R;
    S = 0.5 * (S + S.transpose());
    const Eigen::LLT<Eigen::MatrixXd> llt(S);
    const double nis = p.r.dot(llt.solve(p.r));
    const Eigen::MatrixXd W = llt.matrixL().solve(PHt.transpose()).transpose();
    const Eigen::VectorXd dx = W * llt.matrixL().solve(p.r);
    P.selfadjointView<Eigen::Lower>().rankUpdate(W, -1.0);
    P.triangularView<Eigen::StrictlyUpper>() = P.transpose();
    benchmark::DoNotOptimize(nis);
    benchmark::DoNotOptimize(dx.data());
    benchmark::DoNotOptimize(P.data());
  }
}
BENCHMARK(BM_FormerPMinusWWt)->Arg(3)->Arg(30)->Arg(87);

}  // namespace
}  // namespace vigil

BENCHMARK_MAIN();
