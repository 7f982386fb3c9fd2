#include "bridge.hpp"

#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/kinematics.hpp>

namespace pinid
{
  std::vector<casadi::Function>
  make_frame_functions(const ADModel & model, const std::vector<pinocchio::FrameIndex> & frames)
  {
    const casadi_int nf = static_cast<casadi_int>(frames.size());
    ADData data(model);
    SX q = SX::sym("q", model.nq), v = SX::sym("v", model.nv);
    pinocchio::forwardKinematics(model, data, to_eigen(q), to_eigen(v));
    pinocchio::updateFramePlacements(model, data);

    SX translation = SX::zeros(3, nf), rotation = SX::zeros(3, 3 * nf);
    SX planar_pose = SX::zeros(3, nf), velocity = SX::zeros(6, nf), planar_velocity = SX::zeros(3, nf);
    for (casadi_int k = 0; k < nf; ++k)
    {
      const auto & oMf = data.oMf[frames[static_cast<std::size_t>(k)]];
      const SX p = to_sx(oMf.translation()), R = to_sx(oMf.rotation());
      translation(casadi::Slice(), k) = p;
      rotation(casadi::Slice(), casadi::Slice(3 * k, 3 * k + 3)) = R;
      planar_pose(0, k) = p(0);
      planar_pose(1, k) = p(2);
      // Angle of the rotation about world y (x-z plane): exact for planar rotations, and the
      // angle of the x-z projection otherwise.
      planar_pose(2, k) = atan2(R(0, 2) - R(2, 0), R(0, 0) + R(2, 2));

      const auto vf = pinocchio::getFrameVelocity(
        model, data, frames[static_cast<std::size_t>(k)], pinocchio::LOCAL_WORLD_ALIGNED);
      const SX lin = to_sx(vf.linear()), ang = to_sx(vf.angular());
      velocity(casadi::Slice(0, 3), k) = lin;
      velocity(casadi::Slice(3, 6), k) = ang;
      planar_velocity(0, k) = lin(0);
      planar_velocity(1, k) = lin(2);
      planar_velocity(2, k) = ang(1);
    }
    const auto opts = function_options();
    return {
      casadi::Function("frame_translation", {q}, {SX::densify(translation)}, {"q"}, {"p"}, opts),
      casadi::Function("frame_rotation", {q}, {SX::densify(rotation)}, {"q"}, {"R"}, opts),
      casadi::Function(
        "frame_planar_pose", {q}, {SX::densify(planar_pose)}, {"q"}, {"pose"}, opts),
      casadi::Function(
        "frame_velocity", {q, v}, {SX::densify(velocity)}, {"q", "v"}, {"velocity"}, opts),
      casadi::Function(
        "frame_planar_velocity", {q, v}, {SX::densify(planar_velocity)}, {"q", "v"},
        {"velocity"}, opts),
    };
  }
} // namespace pinid
