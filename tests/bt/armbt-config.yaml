# The armbt config the tree-language tests run under (conftest.py sets ARMBT_CONFIG): the malformed
# corpus includes toy subtrees from ../trees, which a tree may do only from a configured include path.
include_path: [trees]
