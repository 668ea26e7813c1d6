#include "workpiece_file.hpp"

#include <filesystem>
#include <stdexcept>

#include <tinyxml2.h>

namespace tracetwin::sim {

namespace {
namespace fs = std::filesystem;
using tinyxml2::XMLElement;

std::string printed(tinyxml2::XMLDocument& doc) {
  tinyxml2::XMLPrinter p;
  doc.Print(&p);
  return p.CStr();
}

// Copies `from`'s children under a new <mujoco> root of `to`, optionally wrapped in <wrap>.
void copy_children(const XMLElement& from, tinyxml2::XMLDocument& to, const char* wrap) {
  XMLElement* root = to.FirstChildElement("mujoco");
  XMLElement* parent = root;
  if (wrap) {
    parent = to.NewElement(wrap);
    root->InsertEndChild(parent);
  }
  for (const XMLElement* c = from.FirstChildElement(); c; c = c->NextSiblingElement())
    parent->InsertEndChild(c->DeepClone(&to));
}

void absolute_files(XMLElement& section, const fs::path& dir) {
  for (XMLElement* a = section.FirstChildElement(); a; a = a->NextSiblingElement()) {
    const char* file = a->Attribute("file");
    if (file && !fs::path(file).is_absolute())
      a->SetAttribute("file", (dir / file).lexically_normal().string().c_str());
  }
}
}  // namespace

// MuJoCo refuses an included file with nothing in it: an empty section stands in.
std::string empty_mjcf() {
  return "<mujoco><custom/></mujoco>\n";
}

WorkpieceParts split_workpiece_file(const std::string& path) {
  tinyxml2::XMLDocument in;
  if (in.LoadFile(path.c_str()) != tinyxml2::XML_SUCCESS)
    throw std::runtime_error("workpiece " + path + ": " +
                             (in.ErrorID() == tinyxml2::XML_ERROR_FILE_NOT_FOUND
                                  ? std::string("cannot read the file")
                                  : std::string("not XML: ") + in.ErrorStr()));
  XMLElement* root = in.FirstChildElement("mujoco");
  if (!root || root->NextSiblingElement())
    throw std::runtime_error("workpiece " + path + ": expected one <mujoco> element at the top");
  const fs::path dir = fs::absolute(path).parent_path();
  tinyxml2::XMLDocument body, top;
  body.InsertEndChild(body.NewElement("mujoco"));
  top.InsertEndChild(top.NewElement("mujoco"));
  bool sections = false, geoms = false;
  for (XMLElement* c = root->FirstChildElement(); c; c = c->NextSiblingElement()) {
    const std::string name = c->Name();
    if (name == "asset" || name == "custom") {
      sections = true;
      absolute_files(*c, dir);
      top.FirstChildElement("mujoco")->InsertEndChild(c->DeepClone(&top));
    } else if (name == "worldbody") {
      sections = true;
      copy_children(*c, body, nullptr);
    } else if (name == "geom" || name == "site" || name == "body") {
      geoms = true;
      body.FirstChildElement("mujoco")->InsertEndChild(c->DeepClone(&body));
    } else {
      throw std::runtime_error("workpiece " + path + ": <" + name +
                               "> is not part of a workpiece file (expected <asset>, <custom> "
                               "and <worldbody>, or only geoms)");
    }
  }
  if (sections && geoms)
    throw std::runtime_error("workpiece " + path +
                             ": geoms beside <worldbody>: put every geom inside <worldbody>");
  if (!body.FirstChildElement("mujoco")->FirstChildElement())
    throw std::runtime_error("workpiece " + path + ": no geom (the workpiece body would be empty)");
  return {printed(body), top.FirstChildElement("mujoco")->FirstChildElement() ? printed(top)
                                                                              : empty_mjcf()};
}

}  // namespace tracetwin::sim
