# Converts a folder of pairs with gltf-uvpreserve, in parallel and incrementally:
#
#   pairs/NAME/scene.glb + pairs/NAME/remesh.glb  ->  out/NAME.glb
#
#   make -f examples/assets.mk -j8                      # build what is out of date
#   make -f examples/assets.mk -j8 -k                   # keep going past a broken pair
#   make -f examples/assets.mk UVPRESERVE=build/gltf-uvpreserve PAIRS=art/pairs OUT=dist
#   make -f examples/assets.mk UVPFLAGS="-q --draco"             # for Draco-only AR viewers
#   make -f examples/assets.mk UVPFLAGS="-q --watertight -noq"   # closed meshes for printing
#
# Each conversion writes out/NAME.d (--depfile): the output depends on every file the tool read,
# including a .gltf's external buffers and images, so touching any of them rebuilds just that
# asset. A failed conversion leaves no out/NAME.glb behind (the tool never writes a partial file,
# and the recipe removes a stale one first), so the next make retries it.
# Pair names may not contain spaces (make's wildcard and pattern rules cannot carry them).

UVPRESERVE ?= gltf-uvpreserve
PAIRS ?= pairs
OUT ?= out
UVPFLAGS ?= -q

NAMES := $(sort $(notdir $(patsubst %/,%,$(dir $(wildcard $(PAIRS)/*/scene.glb)))))
OUTPUTS := $(NAMES:%=$(OUT)/%.glb)

.PHONY: all clean
.DELETE_ON_ERROR:

all: $(OUTPUTS)

$(OUT)/%.glb: $(PAIRS)/%/scene.glb $(PAIRS)/%/remesh.glb | $(OUT)
	@rm -f $@
	$(UVPRESERVE) $(PAIRS)/$*/scene.glb $(PAIRS)/$*/remesh.glb -o $@ --depfile $(OUT)/$*.d $(UVPFLAGS)

$(OUT):
	mkdir -p $@

clean:
	rm -rf $(OUT)

-include $(OUTPUTS:.glb=.d)
