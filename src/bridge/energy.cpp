#include "bridge.hpp"

#include <pinocchio/algorithm/center-of-mass.hpp>
#include <pinocchio/algorithm/energy.hpp>

namespace pinid
{
  std::vector<casadi::Function> make_energy_functions(const ADModel & model)
  {
    const auto opts = function_options();
    SX q = SX::sym("q", model.nq), v = SX::sym("v", model.nv);
    const ADVector qe = to_eigen(q), ve = to_eigen(v);

    ADData data(model);
    pinocchio::centerOfMass(model, data, qe, ve);
    const SX com = to_sx(data.com[0]), vcom = to_sx(data.vcom[0]);

    ADData data_k(model);
    const SX kinetic = pinocchio::computeKineticEnergy(model, data_k, qe, ve);
    ADData data_p(model);
    const SX potential = pinocchio::computePotentialEnergy(model, data_p, qe);

    return {
      casadi::Function("com", {q}, {com}, {"q"}, {"com"}, opts),
      casadi::Function("com_velocity", {q, v}, {vcom}, {"q", "v"}, {"vcom"}, opts),
      casadi::Function("kinetic_energy", {q, v}, {kinetic}, {"q", "v"}, {"T"}, opts),
      casadi::Function("potential_energy", {q}, {potential}, {"q"}, {"V"}, opts),
    };
  }
} // namespace pinid
