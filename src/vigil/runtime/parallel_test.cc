#include "vigil/runtime/parallel.h"

#include <gtest/gtest.h>

#include <atomic>
#include <stdexcept>
#include <vector>

namespace vigil {
namespace {

TEST(ParallelForEach, RunsEveryIndexExactlyOnce) {
  for (int jobs : {0, 1, 2, 7}) {
    std::vector<std::atomic<int>> calls(25);
    ParallelForEach(jobs)(calls.size(), [&](std::size_t i) { ++calls[i]; });
    for (std::size_t i = 0; i < calls.size(); ++i) EXPECT_EQ(calls[i].load(), 1) << "jobs " << jobs;
  }
}

TEST(ParallelForEach, RethrowsABodysExceptionAfterTheOthersFinished) {
  std::atomic<int> finished{0};
  auto body = [&](std::size_t i) {
    if (i == 3) throw std::runtime_error("index 3");
    ++finished;
  };
  EXPECT_THROW(ParallelForEach(2)(10, body), std::runtime_error);
  EXPECT_EQ(finished.load(), 9);
}

TEST(ParallelForEach, NoIndexIsNoCall) {
  int calls = 0;
  ParallelForEach(4)(0, [&](std::size_t) { ++calls; });
  EXPECT_EQ(calls, 0);
}

}  // namespace
}  // namespace vigil
