// A workpiece file as the cell loads it. The file is an MJCF document of its own:
//   <mujoco>
//     <asset> meshes, textures, materials it needs </asset>      (optional)
//     <custom> its tasks, <text name="task:NAME" data="x y z nx ny nz ..."/> </custom> (optional)
//     <worldbody> the geoms of the workpiece body </worldbody>
//   </mujoco>
// or, the short form, only the geoms as the root's children. The cell includes the body's part
// inside its `workpiece` body and the rest at its top level, where MJCF wants assets.
#pragma once

#include <string>

namespace tracetwin::sim {

struct WorkpieceParts {
  std::string body_xml;  ///< an MJCF document whose children go into the workpiece body
  std::string top_xml;   ///< an MJCF document whose children go to the cell's top level
};

/// Splits the workpiece file at `path`; asset files it names (`file="..."`) are made absolute
/// against the workpiece file's folder. Throws std::runtime_error naming the file and the
/// element when the file is not such a document.
WorkpieceParts split_workpiece_file(const std::string& path);

/// An MJCF document that adds nothing (the parts of a cell with no workpiece).
std::string empty_mjcf();

}  // namespace tracetwin::sim
