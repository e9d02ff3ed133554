// TimeSeries (core/time_series.h): a copy keeps the reservation of its original, so that the
// first append after copying a checkpoint does not reallocate every column (issue 15).
#include "bumpless/core/time_series.h"

#include <array>
#include <cstddef>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

namespace bumpless {
namespace {

TimeSeries Reserved(std::size_t rows, std::size_t filled) {
  TimeSeries ts({"t [s]", "y [m]", "F [N]"});
  ts.Reserve(rows);
  for (std::size_t i = 0; i < filled; ++i) {
    const double x = static_cast<double>(i);
    ts.Append(std::array{x, 2.0 * x, 3.0 * x});
  }
  return ts;
}

// Every column holds at least `rows` without reallocating, and one more append keeps its buffer.
void ExpectRoomFor(TimeSeries& ts, std::size_t rows, const std::string& what) {
  std::vector<const double*> before;
  for (std::size_t c = 0; c < ts.columns(); ++c) {
    EXPECT_GE(ts.column(c).capacity(), rows) << what << ", column " << c;
    before.push_back(ts.column(c).data());
  }
  ts.Append(std::array{-1.0, -2.0, -3.0});
  for (std::size_t c = 0; c < ts.columns(); ++c) {
    EXPECT_EQ(ts.column(c).data(), before[c]) << what << ": column " << c << " reallocated";
    EXPECT_EQ(ts.column(c).back(), -(static_cast<double>(c) + 1.0)) << what;
  }
}

TEST(TimeSeriesTest, ACopyKeepsTheReservationOfItsOriginal) {
  const TimeSeries original = Reserved(1000, 10);
  TimeSeries copy(original);
  EXPECT_EQ(copy.headers(), original.headers());
  for (std::size_t c = 0; c < copy.columns(); ++c) EXPECT_EQ(copy.column(c), original.column(c));
  ExpectRoomFor(copy, 1000, "copy-constructed");

  TimeSeries assigned = Reserved(5, 5);  // a smaller buffer to start with
  assigned = original;
  EXPECT_EQ(assigned.rows(), 10u);
  EXPECT_EQ(assigned.column("F"), original.column("F"));
  ExpectRoomFor(assigned, 1000, "copy-assigned");

  TimeSeries self = Reserved(100, 3);
  const TimeSeries& alias = self;
  self = alias;  // self-assignment keeps the rows
  EXPECT_EQ(self.rows(), 3u);
  ExpectRoomFor(self, 100, "self-assigned");

  TimeSeries moved(std::move(copy));
  EXPECT_EQ(moved.rows(), 11u);
  ExpectRoomFor(moved, 1000, "moved");

  // The original is untouched by the appends to its copies.
  EXPECT_EQ(original.rows(), 10u);
}

}  // namespace
}  // namespace bumpless
