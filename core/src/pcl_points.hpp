// Eigen points ↔ PCL clouds, for the few core/src files that use PCL. Internal to core/src.
#pragma once

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include "tracetwin/core/geometry.hpp"

namespace tracetwin::core::detail {

inline pcl::PointXYZ to_pcl_point(const Eigen::Vector3d& x) {
  return {static_cast<float>(x.x()), static_cast<float>(x.y()), static_cast<float>(x.z())};
}

inline pcl::PointCloud<pcl::PointXYZ>::Ptr to_pcl(const Points& p) {
  pcl::PointCloud<pcl::PointXYZ>::Ptr c(new pcl::PointCloud<pcl::PointXYZ>);
  c->reserve(p.size());
  for (const auto& x : p) c->push_back(to_pcl_point(x));
  return c;
}

inline Points from_pcl(const pcl::PointCloud<pcl::PointXYZ>& c) {
  Points p(c.size());
  for (std::size_t i = 0; i < c.size(); ++i) p[i] = c[i].getVector3fMap().cast<double>();
  return p;
}

}  // namespace tracetwin::core::detail
