"""The single-process training driver and the builder interface that agents implement."""
from sdpg_control.experiments.builder import AgentBuilder, ReturnDistribution
from sdpg_control.experiments.config import ExperimentConfig, override_config
from sdpg_control.experiments.run_experiment import Experiment, LearningActor

__all__ = ["AgentBuilder", "Experiment", "ExperimentConfig", "LearningActor", "ReturnDistribution",
           "override_config"]
