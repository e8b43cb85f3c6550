"""Decentralized control of interconnected systems (thesis Ch. 8, §8.2-8.4).

N subsystems ``x_i' = A_i(t) x_i + B_i(t) u_i + H_i(y, t)`` (8.2.1), each with a local gain
``u_i = k_i x_i`` from its own Riccati equation with a prescribed degree of stability
(8.2.8)-(8.2.12), the certificate ``||x(t)|| <= sqrt(delta / theta) ||x(0)|| e^{-alpha t}``
(the corrected (8.2.18), docs/errata.md), closed-loop runs that check ``V' <= -2 alpha V``,
connective stability under structural perturbations, a manipulator's DC-motor actuators
as subsystems (§8.3, Theorem 8.3.1) and decentralized adaptive control (§8.4).
"""

from ._actuators import ActuatedArm as ActuatedArm
from ._actuators import ActuatorRun as ActuatorRun
from ._actuators import simulate_actuators as simulate_actuators
from ._adaptive import AdaptiveRun as AdaptiveRun
from ._adaptive import DecentralizedAdaptiveDesign as DecentralizedAdaptiveDesign
from ._adaptive import bundled_subsystem_plants as bundled_subsystem_plants
from ._adaptive import design_decentralized_adaptive as design_decentralized_adaptive
from ._adaptive import load_subsystem_plant as load_subsystem_plant
from ._adaptive import simulate_decentralized_adaptive as simulate_decentralized_adaptive
from ._bounds import InterconnectionBounds as InterconnectionBounds
from ._bounds import estimate_gain as estimate_gain
from ._bounds import growth_checks as growth_checks
from ._bounds import interconnection_bounds as interconnection_bounds
from ._chain import chain_system as chain_system
from ._checks import Check as Check
from ._checks import check_controllability as check_controllability
from ._checks import check_matching as check_matching
from ._checks import matched_interconnections as matched_interconnections
from ._closed_loop import ClosedLoop as ClosedLoop
from ._closed_loop import closed_loop as closed_loop
from ._closed_loop import interconnection_pairs as interconnection_pairs
from ._connective import ConnectiveResult as ConnectiveResult
from ._connective import connective_stability as connective_stability
from ._design import DecentralizedDesign as DecentralizedDesign
from ._design import LocalGain as LocalGain
from ._design import design_decentralized as design_decentralized
from ._files import bundled_systems as bundled_systems
from ._files import load_system as load_system
from ._files import parse_system as parse_system
from ._riccati import RiccatiSolution as RiccatiSolution
from ._riccati import riccati_residual as riccati_residual
from ._riccati import solve_algebraic as solve_algebraic
from ._riccati import solve_algebraic_many as solve_algebraic_many
from ._riccati import solve_differential as solve_differential
from ._simulate import DecentralizedRun as DecentralizedRun
from ._simulate import simulate_decentralized as simulate_decentralized
from ._system import InterconnectedSystem as InterconnectedSystem
from ._system import Subsystem as Subsystem

__all__ = [
    "ActuatedArm",
    "ActuatorRun",
    "AdaptiveRun",
    "Check",
    "ClosedLoop",
    "ConnectiveResult",
    "DecentralizedAdaptiveDesign",
    "DecentralizedDesign",
    "DecentralizedRun",
    "InterconnectedSystem",
    "InterconnectionBounds",
    "LocalGain",
    "RiccatiSolution",
    "Subsystem",
    "bundled_subsystem_plants",
    "bundled_systems",
    "chain_system",
    "check_controllability",
    "check_matching",
    "closed_loop",
    "connective_stability",
    "design_decentralized",
    "design_decentralized_adaptive",
    "estimate_gain",
    "growth_checks",
    "interconnection_bounds",
    "interconnection_pairs",
    "load_subsystem_plant",
    "load_system",
    "matched_interconnections",
    "parse_system",
    "riccati_residual",
    "simulate_actuators",
    "simulate_decentralized",
    "simulate_decentralized_adaptive",
    "solve_algebraic",
    "solve_algebraic_many",
    "solve_differential",
]
