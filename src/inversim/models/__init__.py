"""Ready models built on the engine: the paper's inverter and bird (:mod:`.inverter`), the
``chain4`` benchmark (:mod:`.chain4`) and the validation double pendulum
(:mod:`.double_pendulum`)."""
