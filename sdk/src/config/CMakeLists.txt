# config: the YAML loader, its public reader and the validate() methods of the option structs.
target_sources(r2r PRIVATE problems.cpp validate.cpp effects_validate.cpp chain_validate.cpp schema.cpp config.cpp yaml_reader.cpp config_loader.cpp)
