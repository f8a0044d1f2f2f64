"""The FMU block's file reading (blocks.fmu.loading) and its instances (blocks.fmu.instance)
are modules of their own; the names blocks.fmu.block had are the same objects there."""
from blocks.fmu import block, exchange, instance, loading


def test_the_fmu_block_module_keeps_its_public_names():
    assert block.FMUError is instance.FMUError
    assert block.resolve_fmu_path is loading.resolve_fmu_path
    assert block.output_dependencies is loading.output_dependencies
    assert block.group_variables_or_error is loading.group_variables_or_error
    assert block.FMU.__module__ == "blocks.fmu.block"


def test_model_exchange_instances_extend_the_co_simulation_instance():
    assert issubclass(exchange.ExchangeInstance, instance._Instance)
    assert block._Instance is instance._Instance
