#pragma once
// The "On a real EV3" section of `nfoc reproduce` (issue 17): the ranges with the EV3's sampled
// loop, sensors, estimator and battery, how they fall with the period, how much of each capture
// range the gyro cannot report, and one run's estimate beside the truth. Internal to the robot
// layer: ReproducePaper calls it and adds what it returns to the report.
#include <string>
#include <vector>

#include "nfoc/twr/paper_reproduction.hpp"

namespace nfoc::internal {

struct RealEv3Section {
  struct File {
    std::string name, contents;  ///< a data file the figures read, relative to out_dir
  };
  struct Figure {
    std::string name, gnuplot;  ///< stem and gnuplot body (run in out_dir)
    int width = 900, height = 600;
  };
  std::vector<Claim> claims;
  std::vector<File> data;
  std::vector<Figure> figures;
};

/// Measures the section; the caller writes its data and draws its figures. --quick: a 2 deg
/// resolution on a 10 deg scan and a 5 deg grid for the gyro's share; else 0.1 deg, 2.5 deg and
/// 1 deg.
RealEv3Section MeasureRealEv3(const ReproduceOptions& options);

}  // namespace nfoc::internal
