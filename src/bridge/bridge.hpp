// Shared declarations of the pinid Pinocchio-CasADi bridge.
//
// Each algorithm lives in its own translation unit: Pinocchio's algorithms instantiated on
// casadi::SX are expensive to compile, and separate TUs build in parallel with lower peak memory.
#pragma once

// pinocchio/autodiff/casadi.hpp must come before every other Pinocchio header.
#include <pinocchio/autodiff/casadi.hpp>

#include <pinocchio/multibody/data.hpp>
#include <pinocchio/multibody/model.hpp>

#include <string>
#include <vector>

namespace pinid
{
  using SX = casadi::SX;
  using ADModel = pinocchio::ModelTpl<SX>;
  using ADData = pinocchio::DataTpl<SX>;
  using ADVector = Eigen::Matrix<SX, Eigen::Dynamic, 1>;

  /// Eigen vector of SX scalars holding the entries of a column SX.
  inline ADVector to_eigen(const SX & s)
  {
    ADVector out(s.size1());
    pinocchio::casadi::copy(s, out);
    return out;
  }

  /// Dense SX matrix holding an Eigen matrix of SX scalars.
  template<typename M>
  SX to_sx(const Eigen::MatrixBase<M> & m)
  {
    SX out(m.rows(), m.cols());
    pinocchio::casadi::copy(m, out);
    return SX::densify(out);
  }

  /// Options given to every generated casadi::Function.
  casadi::Dict function_options();

  casadi::Function make_aba(const ADModel & model);
  casadi::Function make_rnea(const ADModel & model);
  casadi::Function make_crba(const ADModel & model);
  /// frame_translation, frame_rotation, frame_planar_pose, frame_velocity, frame_planar_velocity
  std::vector<casadi::Function>
  make_frame_functions(const ADModel & model, const std::vector<pinocchio::FrameIndex> & frames);
  /// com, com_velocity, kinetic_energy, potential_energy
  std::vector<casadi::Function> make_energy_functions(const ADModel & model);
} // namespace pinid
