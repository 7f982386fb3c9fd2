// Python module pinid._bridge: URDF -> Pinocchio model -> casadi::SX -> serialized casadi::Function.
//
// No CasADi or Pinocchio object crosses the binding boundary: Functions travel as the strings of
// casadi::Function::serialize(), which Python's casadi.Function.deserialize reads back.
#include "bridge.hpp"

#include <casadi/config.h>
#include <pinocchio/parsers/urdf.hpp>

#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <map>
#include <stdexcept>
#include <string>
#include <vector>

namespace py = pybind11;

namespace pinid
{
  casadi::Dict function_options()
  {
    // Common-subexpression elimination shrinks the expression graphs of the recursive algorithms.
    return casadi::Dict{{"cse", true}};
  }

  namespace
  {
    pinocchio::Model load_model(const std::string & urdf_xml)
    {
      pinocchio::Model model;
      try
      {
        pinocchio::urdf::buildModelFromXML(urdf_xml, model);
      }
      catch (const std::exception & e)
      {
        throw std::invalid_argument(std::string("cannot build a Pinocchio model from the URDF: ") + e.what());
      }
      return model;
    }

    /// Frame index of a name; when a link and a joint share it (their frames coincide in a URDF),
    /// the link (BODY) frame is taken, then operational, joint and fixed-joint frames.
    pinocchio::FrameIndex find_frame(const pinocchio::Model & model, const std::string & name)
    {
      for (const auto type :
           {pinocchio::BODY, pinocchio::OP_FRAME, pinocchio::JOINT, pinocchio::FIXED_JOINT,
            pinocchio::SENSOR})
        if (model.existFrame(name, type))
          return model.getFrameId(name, type);
      throw py::key_error("unknown frame '" + name + "'");
    }

    py::dict model_info(const std::string & urdf_xml)
    {
      const pinocchio::Model model = load_model(urdf_xml);
      std::vector<std::string> joints(model.names.begin() + 1, model.names.end());
      std::vector<std::string> frames;
      for (const auto & f : model.frames)
        frames.push_back(f.name);
      py::dict info;
      info["name"] = model.name;
      info["nq"] = model.nq;
      info["nv"] = model.nv;
      info["joint_names"] = joints;
      info["frame_names"] = frames;
      info["gravity"] = std::vector<double>(
        model.gravity.linear().data(), model.gravity.linear().data() + 3);
      return info;
    }

    std::map<std::string, std::string>
    build_functions(const std::string & urdf_xml, const std::vector<std::string> & frame_names)
    {
      const pinocchio::Model model = load_model(urdf_xml);
      std::vector<pinocchio::FrameIndex> frames;
      for (const auto & name : frame_names)
      {
        frames.push_back(find_frame(model, name));
      }
      const ADModel ad_model = model.template cast<SX>();

      std::vector<casadi::Function> functions = {
        make_aba(ad_model), make_rnea(ad_model), make_crba(ad_model)};
      for (auto && f : make_frame_functions(ad_model, frames))
        functions.push_back(f);
      for (auto && f : make_energy_functions(ad_model))
        functions.push_back(f);

      std::map<std::string, std::string> out;
      for (const auto & f : functions)
        out[f.name()] = f.serialize();
      return out;
    }
  } // namespace
} // namespace pinid

PYBIND11_MODULE(_bridge, m)
{
  m.doc() = "Pinocchio algorithms on casadi::SX, returned as serialized casadi.Function strings.";
  m.def(
    "model_info", &pinid::model_info, py::arg("urdf_xml"),
    "Dimensions, joint names, frame names and gravity of the model built from a URDF string.");
  m.def(
    "build_functions", &pinid::build_functions, py::arg("urdf_xml"), py::arg("frame_names"),
    "Dict name -> serialized casadi.Function for the model built from a URDF string.");
  m.attr("pinocchio_version") = PINOCCHIO_VERSION;
  m.attr("casadi_version") = CASADI_VERSION_STRING;
}
