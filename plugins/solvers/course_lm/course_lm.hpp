#pragma once
/// @file course_lm.hpp
/// Solver `course_lm`: the course's own `lm.m`, reimplemented from its description
/// (lesson 7 of the course; docs/models.md, "Solvers"), so course users see the slides' numbers and iteration counts.
///
/// It works on the course's parameter vector q = p + model.course_offset() (k = 1 + s):
/// relative central-difference Jacobian with step dp·q_j (dp = 0.001; a q_j that starts at 0
/// is frozen forever, as in the course), λ₀ = 1e-5·max(diag JᵀJ), Marquardt damping
/// λ·diag(JᵀJ), gain ratio ρ = ΔF / (hᵀ(λh + Jᵀr)), Nielsen's update on acceptance
/// (ρ > 1e-6), λ·ν and ν·2 on rejection, steps clipped to ±100·|q_init|, and the stop tests
/// max|h/q| < 1e-6 or max|Jᵀr| < 1e-6 after iteration 2, or 200000·N iterations.
/// Where the course's MATLAB would divide by a frozen (zero) parameter, the frozen columns
/// are left out of the step and of the step test. Point weights, if any, are applied.
namespace imucal {
class Registry;
void register_course_lm(Registry& registry);
}  // namespace imucal
