# Subtrees shared by the pen-handling trees.
subtrees:
  pen_cycle:
    params:
      pen: null            # required: red | green | blue | black
    root:
      sequence:
        name: "${pen} pen"
        memory: true
        children:
          - retry:
              name: "pick ${pen} (2 tries)"
              num_failures: 2
              child:
                Pick: {pen: $pen, approach: 80mm, lift: 100mm}
          - ShowToCamera: {pen: $pen}
          - PlacePen: {pen: $pen, drop: 8mm}
