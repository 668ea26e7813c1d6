// Trimming a demonstrated path's ends to the scanned edge: a contact path along an edge ends
// where the edge ends. A hand that runs on past the end, or falls off it round the part's
// corner, leaves points the edge does not carry.
#pragma once

#include <cstddef>

#include <vector>

#include "tracetwin/core/geometry.hpp"
#include "tracetwin/core/path.hpp"

namespace tracetwin::core {

/// `pipeline.ends`.
struct PathEndParams {
  bool trim = true;  ///< `trim`
  /// `stretch_mm`: the edge near an end is the corner points within `band_mm` of the path's
  /// last stretch of this length.
  double stretch_m = 20e-3;
  double band_m = 3e-3;  ///< `band_mm` (as fusion.segment_band_mm)
  int min_points = 10;   ///< `min_points`: fewer corner points near an end: it is kept
  /// `allowance_mm`: how far short of an edge's real end its corner points stop. Moving least
  /// squares rounds the part's corner over part of its radius and the corner fit needs both
  /// faces: on the twin's box, cube and freeform parts they stop 1.8-3.2 mm short (10 mm MLS
  /// radius). A point farther than this past the last corner point is past the edge.
  double allowance_m = 3e-3;
  /// `off_edge_mm`: a point past the last corner point that leaves the edge's line by more
  /// than this has fallen off the end (the registered hand stays within ~0.5 mm of the edge).
  double off_edge_m = 1.5e-3;
  /// `end_face`: where the scanned surface shows the part's end face at an end of the edge
  /// (surface points within `end_face_radius_mm` of the corner points' reach and of their line,
  /// normals within `end_face_max_angle_deg` of the edge's direction), the path stops at that
  /// face: beyond it there is no part to trace. MLS turns the normals near a vertex over about
  /// its radius, so the face's own points count only where they face along the edge; the
  /// radius is corner_radius_mm's (the faces beside an edge are fitted over as much), as a face
  /// seen near grazing incidence is sampled sparsely.
  bool end_face = true;
  /// `hand_ends`: the registered path's ends put back where the hand's were along it
  /// (keep_hand_ends) before the scanned edge trims them. The registration aligns the path
  /// across the edge; along it, where the edge runs on past the task (a rim, an edge longer
  /// than the task), nothing but the demonstration says where the task ends, and a shift that
  /// corrects the hand's drift across one stretch moves the ends along another (on a half arc,
  /// the shift that pulls its middle onto the rim pushes both ends past the task's). Where the
  /// scanned edge ends (its corner points' reach, an end face), trim_path_ends still cuts.
  bool hand_ends = true;
  double end_face_radius_m = 20e-3;
  double end_face_max_angle_rad = 30.0 * M_PI / 180.0;
};

/// The scanned surface (points and their normals) that trim_path_ends looks for end faces in;
/// both null: no end face is looked for.
struct EndFaces {
  const Points* points = nullptr;
  const std::vector<Eigen::Vector3d>* normals = nullptr;
};

struct PathEnds {
  Points path;                  ///< the trimmed path
  std::size_t first = 0;        ///< index in the input of its first point
  std::size_t trimmed_end = 0;  ///< points dropped at the end
};

/// Each end of `path` (registered, in the edges' frame): the corner points within band of its
/// last stretch, their line (PCA) and how far they reach along the path's direction there; the
/// end's points beyond that reach by more than allowance, or beyond it and farther than
/// off_edge from the line, are dropped. An end with fewer than min_points corner points near
/// it is kept. Where `faces` shows the part's end face there (PathEndParams::end_face), the
/// points beyond it are dropped too. At least two points stay.
PathEnds trim_path_ends(const Points& path, const Points& edges, const PathEndParams& params,
                        const EndFaces& faces = {});

/// `registered` (the path after the registration, point for point `hand` moved) with its
/// ends put back at the hand's along the path: an end that runs past the projection of the
/// hand's end point onto it (within `reach_m` of that end) is cut there, its last point moved
/// onto the projection; an end short of it is lengthened along its last step. `first` and
/// `trimmed_end` as trim_path_ends gives them; at least two points stay.
PathEnds keep_hand_ends(const Points& registered, const Points& hand, double reach_m = 30e-3);

/// `segments` (indices into the untrimmed path) indexed into the trimmed one: shifted by
/// ends.first, cut at its last point; a segment left with fewer than two points is dropped.
std::vector<Segment> segments_within(const std::vector<Segment>& segments, const PathEnds& ends);

}  // namespace tracetwin::core
