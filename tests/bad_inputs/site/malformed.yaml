liggghts: [unclosed
